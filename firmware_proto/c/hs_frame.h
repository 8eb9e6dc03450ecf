/*
 * hilstation protocol: frames (header + payload + CRC-32, COBS, 0x00 delimiter) and a streaming
 * decoder fed one byte at a time. No heap, caller-owned state, bounded work per byte.
 */
#ifndef HS_FRAME_H
#define HS_FRAME_H

#include <stddef.h>
#include <stdint.h>
#include "hs_messages.h"
#include "hs_status.h"

/* Largest frame on the wire: COBS bytes plus the delimiter. */
#define HS_MAX_WIRE (HS_MAX_ENCODED + 1u)

typedef struct {
    uint8_t version; /* protocol major version */
    uint8_t msg_type;
    uint8_t flags; /* hs_frame_flag_t bits */
    uint16_t seq;
    uint16_t ack_seq;
} hs_header_t;

/* Encodes one frame (COBS + delimiter) into out; cap >= HS_MAX_WIRE always suffices. */
HS_MUST_CHECK hs_status_t hs_frame_encode(const hs_header_t *header, const uint8_t *payload, size_t payload_len,
                                          uint8_t *out, size_t cap, size_t *out_len);

/* Encodes a message: payload then frame. */
HS_MUST_CHECK hs_status_t hs_frame_encode_msg(const hs_header_t *header, const hs_msg_t *msg, uint8_t *out,
                                              size_t cap, size_t *out_len);

typedef enum {
    HS_RX_NONE = 0,  /* byte consumed, nothing complete yet */
    HS_RX_FRAME = 1, /* a frame passed every check: see hs_rx_frame_t */
    HS_RX_ERROR = 2  /* a frame was rejected: see hs_rx_frame_t.error */
} hs_rx_result_t;

typedef enum {
    HS_RXERR_NONE = 0,
    HS_RXERR_FRAMING = 1,      /* invalid COBS or shorter than header + CRC */
    HS_RXERR_CRC = 2,          /* CRC mismatch */
    HS_RXERR_OVERSIZE = 3,     /* more than HS_MAX_ENCODED bytes before a delimiter */
    HS_RXERR_BAD_VERSION = 4,  /* header valid, unknown major version (header is set) */
    HS_RXERR_UNKNOWN_TYPE = 5, /* header valid, unknown message type (header is set) */
    HS_RXERR_MALFORMED = 6     /* payload not decodable (reported by hs_decoder_note_malformed) */
} hs_rx_error_t;

typedef struct {
    uint32_t frames_ok;
    uint32_t framing;
    uint32_t crc;
    uint32_t oversize;
    uint32_t bad_version;
    uint32_t unknown_type;
    uint32_t malformed;
} hs_rx_stats_t;

typedef struct {
    hs_header_t header;     /* valid for HS_RX_FRAME, BAD_VERSION and UNKNOWN_TYPE */
    const uint8_t *payload; /* points into the decoder; valid until the next push */
    size_t payload_len;
    hs_rx_error_t error;
} hs_rx_frame_t;

typedef struct {
    uint8_t buf[HS_MAX_ENCODED];
    size_t len;
    uint8_t skipping; /* after an oversize run: discard up to the next delimiter */
    hs_rx_stats_t stats;
} hs_decoder_t;

void hs_decoder_init(hs_decoder_t *dec);

/* Feeds one received byte. Returns HS_RX_FRAME or HS_RX_ERROR when a frame ended (at a delimiter, or
 * when an oversize run starts), HS_RX_NONE otherwise. */
hs_rx_result_t hs_decoder_push(hs_decoder_t *dec, uint8_t byte, hs_rx_frame_t *out);

/* Counts a frame whose payload failed hs_msg_decode. */
void hs_decoder_note_malformed(hs_decoder_t *dec);

#endif /* HS_FRAME_H */
