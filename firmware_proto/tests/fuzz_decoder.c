/*
 * Randomised robustness test of the C decoder (run under -fsanitize=address,undefined).
 *
 *   fuzz_decoder SEED BYTES
 *
 * Pass 1 feeds BYTES random bytes: no crash, no hang, and no frame accepted (a false accept needs a
 * 32-bit CRC collision plus a valid version and type; with a fixed seed the run is reproducible).
 * Pass 2 sends valid frames whose payload is derived from an id they carry, corrupts the byte stream
 * (bit flips, dropped bytes, inserted bytes, garbage bursts) until at least BYTES bytes went through, and
 * checks that every accepted frame is exactly the frame its id names: no corrupted frame is accepted.
 * Pass 3 decodes random payloads of every message type. Exit status 0 when everything held.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hs_proto.h"

static uint64_t rng_state;

static uint32_t rng(void)
{
    /* xorshift64*: small, fast, reproducible across platforms */
    rng_state ^= rng_state >> 12;
    rng_state ^= rng_state << 25;
    rng_state ^= rng_state >> 27;
    return (uint32_t)((rng_state * 0x2545F4914F6CDD1DULL) >> 32);
}

static const uint8_t types[] = {HS_MSG_HELLO, HS_MSG_SAMPLE, HS_MSG_STATUS, HS_MSG_LOG, HS_MSG_PARAM_SET,
                                HS_MSG_TXN_COMMIT, HS_MSG_DEVICE_INFO, HS_MSG_ACK};

/* The frame with this id: type, header and payload all follow from the id. */
static size_t make_frame(uint32_t id, hs_header_t *h, uint8_t *payload)
{
    uint64_t saved = rng_state;
    size_t len;
    size_t i;
    rng_state = 0x9E3779B97F4A7C15ULL ^ ((uint64_t)id * 0xBF58476D1CE4E5B9ULL);
    if (rng_state == 0u) {
        rng_state = 1u;
    }
    h->version = HS_PROTOCOL_MAJOR;
    h->msg_type = types[rng() % sizeof types];
    h->flags = (uint8_t)(rng() & 3u);
    h->seq = (uint16_t)id;
    h->ack_seq = (uint16_t)rng();
    len = 4u + rng() % (HS_MAX_PAYLOAD - 3u);
    hs_store_u32(payload, id);
    for (i = 4; i < len; ++i) {
        uint32_t r = rng();
        payload[i] = (r & 0x300u) == 0u ? 0u : (uint8_t)r; /* plenty of zeros to exercise COBS */
    }
    rng_state = saved;
    return len;
}

static unsigned long accepted_wrong;
static unsigned long accepted_right;

/* The payload decoded for the decoder's own sake (the sanitizers watch it): every status is an outcome here,
 * none a failure. Kept in a variable: GCC's warn_unused_result (HS_MUST_CHECK) ignores a cast to void. */
static void decode_any_status(uint8_t type, const uint8_t *payload, size_t len, hs_msg_t *msg)
{
    hs_status_t status = hs_msg_decode(type, payload, len, msg);
    (void)status;
}

static void check_frame(const hs_rx_frame_t *fr)
{
    hs_header_t h;
    uint8_t payload[HS_MAX_PAYLOAD];
    size_t len;
    hs_msg_t msg;
    if (fr->payload_len < 4u) {
        ++accepted_wrong;
        return;
    }
    len = make_frame(hs_load_u32(fr->payload), &h, payload);
    if (len != fr->payload_len || memcmp(payload, fr->payload, len) != 0 || h.msg_type != fr->header.msg_type ||
        h.seq != fr->header.seq || h.ack_seq != fr->header.ack_seq || h.flags != fr->header.flags) {
        ++accepted_wrong;
    } else {
        ++accepted_right;
    }
    decode_any_status(fr->header.msg_type, fr->payload, fr->payload_len, &msg);
}

int main(int argc, char **argv)
{
    unsigned long long total;
    unsigned long long fed = 0;
    unsigned long garbage_accepts = 0;
    unsigned long sent = 0;
    uint32_t id = 0;
    hs_decoder_t dec;
    hs_rx_frame_t fr;
    hs_msg_t msg;
    unsigned long i;

    if (argc != 3) {
        fprintf(stderr, "usage: %s SEED BYTES\n", argv[0]);
        return 2;
    }
    rng_state = strtoull(argv[1], NULL, 10) | 1u;
    total = strtoull(argv[2], NULL, 10);

    /* Pass 1: random bytes. */
    hs_decoder_init(&dec);
    for (fed = 0; fed < total; ++fed) {
        if (hs_decoder_push(&dec, (uint8_t)rng(), &fr) == HS_RX_FRAME) {
            ++garbage_accepts;
        }
    }
    printf("pass 1: %llu random bytes, %lu frames accepted, %lu crc, %lu framing, %lu oversize\n", fed,
           garbage_accepts, (unsigned long)dec.stats.crc, (unsigned long)dec.stats.framing,
           (unsigned long)dec.stats.oversize);

    /* Pass 2: corrupted valid frames. */
    hs_decoder_init(&dec);
    fed = 0;
    while (fed < total) {
        hs_header_t h;
        uint8_t payload[HS_MAX_PAYLOAD];
        uint8_t wire[HS_MAX_WIRE];
        size_t wire_len = 0;
        size_t len = make_frame(++id, &h, payload);
        size_t k;
        if (hs_frame_encode(&h, payload, len, wire, sizeof wire, &wire_len) != HS_OK) {
            printf("FAIL: could not encode frame %lu\n", (unsigned long)id);
            return 1;
        }
        ++sent;
        for (k = 0; k < wire_len; ++k) {
            uint32_t r = rng() % 4000u;
            uint8_t b = wire[k];
            if (r == 0u) {
                continue; /* dropped byte */
            }
            if (r == 1u) {
                b ^= (uint8_t)(1u << (rng() % 8u)); /* bit flip */
            }
            if (r == 2u) { /* inserted byte */
                if (hs_decoder_push(&dec, (uint8_t)rng(), &fr) == HS_RX_FRAME) {
                    check_frame(&fr);
                }
                ++fed;
            }
            if (r == 3u) { /* garbage burst */
                unsigned n = rng() % 64u;
                while (n-- > 0u) {
                    if (hs_decoder_push(&dec, (uint8_t)rng(), &fr) == HS_RX_FRAME) {
                        check_frame(&fr);
                    }
                    ++fed;
                }
            }
            if (hs_decoder_push(&dec, b, &fr) == HS_RX_FRAME) {
                check_frame(&fr);
            }
            ++fed;
        }
    }
    printf("pass 2: %llu bytes, %lu frames sent, %lu accepted intact, %lu accepted corrupted, %lu rejected\n", fed,
           sent, accepted_right, accepted_wrong,
           (unsigned long)(dec.stats.crc + dec.stats.framing + dec.stats.oversize + dec.stats.bad_version +
                           dec.stats.unknown_type));

    /* Pass 3: random payloads for every type. */
    for (i = 0; i < 200000ul; ++i) {
        uint8_t payload[HS_MAX_PAYLOAD + 8u];
        size_t len = rng() % sizeof payload;
        size_t k;
        for (k = 0; k < len; ++k) {
            payload[k] = (uint8_t)rng();
        }
        decode_any_status((uint8_t)rng(), payload, len, &msg);
    }
    printf("pass 3: 200000 random payloads decoded\n");

    if (garbage_accepts != 0u || accepted_wrong != 0u || accepted_right == 0u) {
        printf("FAIL\n");
        return 1;
    }
    printf("fuzz: 3 passed, 0 failed\n");
    return 0;
}
