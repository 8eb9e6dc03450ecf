/*
 * Decodes each file given as a byte stream, as the firmware does (a fresh hs_decoder_t fed one byte at a
 * time, then hs_msg_decode of every accepted frame), and prints one JSON line per file:
 *
 *   {"items": [ITEM, ...], "stats": {"frames_ok": N, ...}}
 *   ITEM: {"frame": HEADER, "payload": "hex", "message": {field: value, ...}}   accepted and decoded
 *         {"error": "malformed", "header": HEADER}                               accepted, payload refused
 *         {"error": "bad_version" | "unknown_type", "header": HEADER}            refused, CRC good
 *         {"error": "framing" | "crc" | "oversize"}                              refused
 *   HEADER: {"version": N, "msg_type": N, "flags": N, "seq": N, "ack_seq": N}
 *
 * tests/test_fuzz.py compares these with hilstation.protocol's Python decoder. Message fields are printed by
 * hs_msg_json (generated from messages.toml by gen/msg_json_to_c.py): f32 as its bits, strings as hex.
 * Built without FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION: the CRC is checked as in the firmware.
 *
 *   decode_dump FILE...
 */
#include <stdio.h>
#include <stdlib.h>

#include "hs_proto.h"

void hs_msg_json(FILE *out, const hs_msg_t *msg);

static const char *const error_names[] = {"none", "framing", "crc", "oversize", "bad_version", "unknown_type",
                                          "malformed"};

static void print_header(const hs_header_t *h)
{
    printf("{\"version\":%u,\"msg_type\":%u,\"flags\":%u,\"seq\":%u,\"ack_seq\":%u}", (unsigned)h->version,
           (unsigned)h->msg_type, (unsigned)h->flags, (unsigned)h->seq, (unsigned)h->ack_seq);
}

static void print_item(hs_decoder_t *dec, hs_rx_result_t r, const hs_rx_frame_t *fr)
{
    hs_msg_t msg;
    size_t i;
    if (r == HS_RX_ERROR) {
        printf("{\"error\":\"%s\"", error_names[fr->error]);
        if (fr->error == HS_RXERR_BAD_VERSION || fr->error == HS_RXERR_UNKNOWN_TYPE) {
            printf(",\"header\":");
            print_header(&fr->header);
        }
        printf("}");
        return;
    }
    if (hs_msg_decode(fr->header.msg_type, fr->payload, fr->payload_len, &msg) != HS_OK) {
        hs_decoder_note_malformed(dec);
        printf("{\"error\":\"malformed\",\"header\":");
        print_header(&fr->header);
        printf("}");
        return;
    }
    printf("{\"frame\":");
    print_header(&fr->header);
    printf(",\"payload\":\"");
    for (i = 0; i < fr->payload_len; ++i) {
        printf("%02x", (unsigned)fr->payload[i]);
    }
    printf("\",\"message\":");
    hs_msg_json(stdout, &msg);
    printf("}");
}

static int dump(const char *path)
{
    FILE *f = fopen(path, "rb");
    hs_decoder_t dec;
    hs_rx_frame_t fr;
    int c;
    int n = 0;
    const hs_rx_stats_t *s = &dec.stats;
    if (f == NULL) {
        perror(path);
        return 1;
    }
    hs_decoder_init(&dec);
    printf("{\"items\":[");
    while ((c = fgetc(f)) != EOF) {
        hs_rx_result_t r = hs_decoder_push(&dec, (uint8_t)c, &fr);
        if (r != HS_RX_NONE) {
            if (n++ > 0) {
                putchar(',');
            }
            print_item(&dec, r, &fr);
        }
    }
    fclose(f);
    printf("],\"stats\":{\"frames_ok\":%lu,\"framing\":%lu,\"crc\":%lu,\"oversize\":%lu,\"bad_version\":%lu,"
           "\"unknown_type\":%lu,\"malformed\":%lu}}\n",
           (unsigned long)s->frames_ok, (unsigned long)s->framing, (unsigned long)s->crc,
           (unsigned long)s->oversize, (unsigned long)s->bad_version, (unsigned long)s->unknown_type,
           (unsigned long)s->malformed);
    return 0;
}

int main(int argc, char **argv)
{
    int i;
    if (argc < 2) {
        fprintf(stderr, "usage: %s FILE...\n", argv[0]);
        return 2;
    }
    for (i = 1; i < argc; ++i) {
        if (dump(argv[i]) != 0) {
            return 1;
        }
    }
    return 0;
}
