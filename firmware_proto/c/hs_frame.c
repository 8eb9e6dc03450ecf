/* hilstation protocol: frames and the streaming decoder. See hs_frame.h and PROTOCOL.md section 1. */
#include "hs_frame.h"

#include "hs_bytes.h"
#include "hs_cobs.h"
#include "hs_crc32.h"

#include <string.h>

static void hs_header_store(uint8_t *p, const hs_header_t *h)
{
    p[0] = h->version;
    p[1] = h->msg_type;
    p[2] = h->flags;
    hs_store_u16(&p[3], h->seq);
    hs_store_u16(&p[5], h->ack_seq);
}

hs_status_t hs_frame_encode(const hs_header_t *header, const uint8_t *payload, size_t payload_len, uint8_t *out,
                            size_t cap, size_t *out_len)
{
    uint8_t frame[HS_MAX_FRAME];
    size_t body_len = HS_HEADER_SIZE + payload_len;
    size_t enc_len = 0;
    hs_status_t st;

    if (header == NULL || out == NULL || out_len == NULL || (payload == NULL && payload_len > 0u)) {
        return HS_ERR_ARGUMENT;
    }
    if (payload_len > HS_MAX_PAYLOAD) {
        return HS_ERR_RANGE;
    }
    hs_header_store(frame, header);
    if (payload_len > 0u) {
        memcpy(&frame[HS_HEADER_SIZE], payload, payload_len);
    }
    hs_store_u32(&frame[body_len], hs_crc32(0u, frame, body_len));
    st = hs_cobs_encode(frame, body_len + HS_CRC_SIZE, out, cap, &enc_len);
    if (st != HS_OK) {
        return st;
    }
    if (enc_len >= cap) {
        return HS_ERR_BUFFER;
    }
    out[enc_len] = 0u;
    *out_len = enc_len + 1u;
    return HS_OK;
}

hs_status_t hs_frame_encode_msg(const hs_header_t *header, const hs_msg_t *msg, uint8_t *out, size_t cap,
                                size_t *out_len)
{
    uint8_t payload[HS_MAX_PAYLOAD];
    size_t len = 0;
    hs_header_t h;
    hs_status_t st;

    if (header == NULL || msg == NULL) {
        return HS_ERR_ARGUMENT;
    }
    st = hs_msg_encode(msg, payload, sizeof payload, &len);
    if (st != HS_OK) {
        return st;
    }
    h = *header;
    h.msg_type = msg->type;
    return hs_frame_encode(&h, payload, len, out, cap, out_len);
}

void hs_decoder_init(hs_decoder_t *dec)
{
    memset(dec, 0, sizeof(*dec));
}

void hs_decoder_note_malformed(hs_decoder_t *dec)
{
    ++dec->stats.malformed;
}

static hs_rx_result_t hs_reject(hs_decoder_t *dec, hs_rx_frame_t *out, hs_rx_error_t error)
{
    out->error = error;
    switch (error) {
    case HS_RXERR_FRAMING:
        ++dec->stats.framing;
        break;
    case HS_RXERR_CRC:
        ++dec->stats.crc;
        break;
    case HS_RXERR_OVERSIZE:
        ++dec->stats.oversize;
        break;
    case HS_RXERR_BAD_VERSION:
        ++dec->stats.bad_version;
        break;
    case HS_RXERR_UNKNOWN_TYPE:
        ++dec->stats.unknown_type;
        break;
    default:
        ++dec->stats.malformed;
        break;
    }
    return HS_RX_ERROR;
}

/* Checks the frame held in dec->buf[0..dec->len) (PROTOCOL.md 1.3, steps 2 to 5). */
static hs_rx_result_t hs_finish(hs_decoder_t *dec, hs_rx_frame_t *out)
{
    size_t len = 0;
    size_t body_len;
    uint32_t sent;

    if (hs_cobs_decode_inplace(dec->buf, dec->len, &len) != HS_OK || len < HS_HEADER_SIZE + HS_CRC_SIZE) {
        return hs_reject(dec, out, HS_RXERR_FRAMING);
    }
    body_len = len - HS_CRC_SIZE;
    sent = hs_load_u32(&dec->buf[body_len]);
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
    /* fuzzing builds only (make fuzz-*): a fuzzer cannot forge a CRC-32, so every frame's payload reaches the
     * decoders and the request handler. Never defined in a firmware or host build (tests/test_fuzz.py checks). */
    (void)sent;
#else
    if (hs_crc32(0u, dec->buf, body_len) != sent) {
        return hs_reject(dec, out, HS_RXERR_CRC);
    }
#endif
    out->header.version = dec->buf[0];
    out->header.msg_type = dec->buf[1];
    out->header.flags = dec->buf[2];
    out->header.seq = hs_load_u16(&dec->buf[3]);
    out->header.ack_seq = hs_load_u16(&dec->buf[5]);
    out->payload = &dec->buf[HS_HEADER_SIZE];
    out->payload_len = body_len - HS_HEADER_SIZE;
    if (out->header.version != HS_PROTOCOL_MAJOR) {
        return hs_reject(dec, out, HS_RXERR_BAD_VERSION);
    }
    if (!hs_msg_type_known(out->header.msg_type)) {
        return hs_reject(dec, out, HS_RXERR_UNKNOWN_TYPE);
    }
    out->error = HS_RXERR_NONE;
    ++dec->stats.frames_ok;
    return HS_RX_FRAME;
}

hs_rx_result_t hs_decoder_push(hs_decoder_t *dec, uint8_t byte, hs_rx_frame_t *out)
{
    hs_rx_result_t result = HS_RX_NONE;

    memset(out, 0, sizeof(*out));
    if (byte == 0u) {
        if (!dec->skipping && dec->len > 0u) {
            result = hs_finish(dec, out);
        }
        dec->skipping = 0;
        dec->len = 0;
        return result;
    }
    if (dec->skipping) {
        return HS_RX_NONE;
    }
    if (dec->len >= HS_MAX_ENCODED) {
        dec->len = 0;
        dec->skipping = 1;
        return hs_reject(dec, out, HS_RXERR_OVERSIZE);
    }
    dec->buf[dec->len++] = byte;
    return HS_RX_NONE;
}
