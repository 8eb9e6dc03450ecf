/*
 * libFuzzer target: the frame decoder (c/hs_frame.c, c/hs_cobs.c) and every message decoder (c/hs_messages.c).
 *
 * Built by `make fuzz-build` with clang -fsanitize=fuzzer,address,undefined and
 * -DFUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION, so a frame whose CRC is wrong is not refused: the fuzzer cannot
 * forge a CRC-32, and without this it would never get past it to the payloads.
 *
 * Beyond "no crash, no sanitizer report", it aborts when:
 * - the streaming decoder, fed one byte at a time, disagrees with the same input judged all at once (split at
 *   every 0x00, each piece decoded whole): the same frames and refusals, in the same order;
 * - an accepted frame's payload decodes, but the message re-encoded and framed again does not decode to the
 *   same header and the same message (the decoders accept only what the encoders can say);
 * - the decoder's counters do not add up to what it returned.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "hs_proto.h"

#define FUZZ_CHECK(cond)                                                                                     \
    do {                                                                                                     \
        if (!(cond)) {                                                                                       \
            __builtin_trap();                                                                                \
        }                                                                                                    \
    } while (0)

typedef struct {
    hs_rx_result_t result;
    hs_rx_error_t error;
    hs_header_t header;
    size_t payload_len;
    uint8_t payload[HS_MAX_PAYLOAD];
} event_t;

static int header_equal(const hs_header_t *a, const hs_header_t *b)
{
    return a->version == b->version && a->msg_type == b->msg_type && a->flags == b->flags && a->seq == b->seq &&
           a->ack_seq == b->ack_seq;
}

static void record(event_t *e, hs_rx_result_t r, const hs_rx_frame_t *fr)
{
    memset(e, 0, sizeof *e);
    e->result = r;
    e->error = fr->error;
    if (r == HS_RX_FRAME || fr->error == HS_RXERR_BAD_VERSION || fr->error == HS_RXERR_UNKNOWN_TYPE) {
        e->header = fr->header;
    }
    if (r == HS_RX_FRAME) {
        FUZZ_CHECK(fr->payload_len <= HS_MAX_PAYLOAD);
        e->payload_len = fr->payload_len;
        memcpy(e->payload, fr->payload, fr->payload_len);
    }
}

static int event_equal(const event_t *a, const event_t *b)
{
    return a->result == b->result && a->error == b->error && header_equal(&a->header, &b->header) &&
           a->payload_len == b->payload_len && memcmp(a->payload, b->payload, a->payload_len) == 0;
}

/* The piece between two delimiters judged whole (PROTOCOL.md 1.3), as an event; HS_RX_NONE for an empty one. */
static void judge_whole(const uint8_t *piece, size_t len, event_t *e)
{
    uint8_t buf[HS_MAX_ENCODED];
    size_t n = 0;
    memset(e, 0, sizeof *e);
    e->result = HS_RX_ERROR;
    if (len == 0u) {
        e->result = HS_RX_NONE;
        return;
    }
    if (len > HS_MAX_ENCODED) {
        e->error = HS_RXERR_OVERSIZE;
        return;
    }
    memcpy(buf, piece, len);
    if (hs_cobs_decode_inplace(buf, len, &n) != HS_OK || n < HS_HEADER_SIZE + HS_CRC_SIZE) {
        e->error = HS_RXERR_FRAMING;
        return;
    }
#ifndef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
    if (hs_crc32(0u, buf, n - HS_CRC_SIZE) != hs_load_u32(&buf[n - HS_CRC_SIZE])) {
        e->error = HS_RXERR_CRC;
        return;
    }
#endif
    e->header.version = buf[0];
    e->header.msg_type = buf[1];
    e->header.flags = buf[2];
    e->header.seq = hs_load_u16(&buf[3]);
    e->header.ack_seq = hs_load_u16(&buf[5]);
    if (e->header.version != HS_PROTOCOL_MAJOR) {
        e->error = HS_RXERR_BAD_VERSION;
        return;
    }
    if (!hs_msg_type_known(e->header.msg_type)) {
        e->error = HS_RXERR_UNKNOWN_TYPE;
        return;
    }
    e->result = HS_RX_FRAME;
    e->error = HS_RXERR_NONE;
    e->payload_len = n - HS_CRC_SIZE - HS_HEADER_SIZE;
    memcpy(e->payload, &buf[HS_HEADER_SIZE], e->payload_len);
}

/* An accepted frame whose payload decodes: encode the message again, frame it, decode that: the same. */
static void round_trip(const hs_rx_frame_t *fr)
{
    hs_msg_t msg, again;
    uint8_t payload[HS_MAX_PAYLOAD], payload2[HS_MAX_PAYLOAD];
    uint8_t wire[HS_MAX_WIRE];
    size_t len = 0, len2 = 0, wire_len = 0, i;
    hs_decoder_t dec;
    hs_rx_frame_t out;
    int frames = 0;

    if (hs_msg_decode(fr->header.msg_type, fr->payload, fr->payload_len, &msg) != HS_OK) {
        return; /* malformed: the firmware NACKs it */
    }
    FUZZ_CHECK(hs_msg_encode(&msg, payload, sizeof payload, &len) == HS_OK);
    FUZZ_CHECK(hs_frame_encode_msg(&fr->header, &msg, wire, sizeof wire, &wire_len) == HS_OK);
    FUZZ_CHECK(wire_len >= 1u && wire[wire_len - 1u] == 0u && memchr(wire, 0, wire_len - 1u) == NULL);
    hs_decoder_init(&dec);
    for (i = 0; i < wire_len; ++i) {
        hs_rx_result_t r = hs_decoder_push(&dec, wire[i], &out);
        FUZZ_CHECK(r != HS_RX_ERROR);
        if (r == HS_RX_FRAME) {
            ++frames;
            FUZZ_CHECK(header_equal(&out.header, &fr->header));
            FUZZ_CHECK(hs_msg_decode(out.header.msg_type, out.payload, out.payload_len, &again) == HS_OK);
            FUZZ_CHECK(hs_msg_encode(&again, payload2, sizeof payload2, &len2) == HS_OK);
            FUZZ_CHECK(len2 == len && memcmp(payload, payload2, len) == 0);
        }
    }
    FUZZ_CHECK(frames == 1);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static hs_decoder_t dec;
    hs_rx_frame_t fr;
    event_t streamed, whole;
    int have_streamed = 0;
    unsigned long events = 0, frames = 0;
    size_t start = 0; /* where the current piece began */
    size_t i;
    hs_msg_t msg;

    hs_decoder_init(&dec);
    for (i = 0; i <= size; ++i) {
        int end = i == size;
        hs_rx_result_t r = end ? HS_RX_NONE : hs_decoder_push(&dec, data[i], &fr);
        if (r != HS_RX_NONE) {
            FUZZ_CHECK(!have_streamed); /* at most one outcome per piece */
            record(&streamed, r, &fr);
            have_streamed = 1;
            ++events;
            if (r == HS_RX_FRAME) {
                ++frames;
                round_trip(&fr);
            }
        }
        if (end || data[i] == 0u) {
            judge_whole(&data[start], i - start, &whole);
            if (end && whole.result != HS_RX_NONE && whole.error != HS_RXERR_OVERSIZE) {
                whole.result = HS_RX_NONE; /* an unfinished frame waits for its delimiter */
            }
            if (whole.result == HS_RX_NONE) {
                FUZZ_CHECK(!have_streamed);
            } else {
                FUZZ_CHECK(have_streamed && event_equal(&streamed, &whole));
            }
            have_streamed = 0;
            start = i + 1u;
        }
    }
    FUZZ_CHECK(dec.stats.frames_ok == frames);
    FUZZ_CHECK(dec.stats.framing + dec.stats.crc + dec.stats.oversize + dec.stats.bad_version +
                   dec.stats.unknown_type + frames ==
               events);

    /* every message decoder on the raw input: the first byte picks the type, known or not. Any status is an
     * outcome here (the sanitizers judge the run); kept in a variable, as GCC's warn_unused_result ignores a
     * cast to void */
    if (size > 0u) {
        hs_status_t status = hs_msg_decode(data[0], &data[1], size - 1u, &msg);
        (void)status;
    }
    return 0;
}
