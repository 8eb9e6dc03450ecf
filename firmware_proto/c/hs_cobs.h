/* hilstation protocol: COBS encoding (Cheshire and Baker), bounded, in caller-owned buffers. */
#ifndef HS_COBS_H
#define HS_COBS_H

#include <stddef.h>
#include <stdint.h>
#include "hs_status.h"

/* Worst-case encoded size of n bytes (no delimiter). */
#define HS_COBS_MAX_ENCODED(n) ((n) + ((n) / 254u) + 1u)

/* Encodes in[0..len) into out (no 0x00 in the result, no delimiter appended).
 * HS_ERR_BUFFER if cap is too small; *out_len is set on HS_OK. */
HS_MUST_CHECK hs_status_t hs_cobs_encode(const uint8_t *in, size_t len, uint8_t *out, size_t cap, size_t *out_len);

/* Decodes in place: buf[0..len) holds one encoded frame without its delimiter; the decoded bytes are
 * written from buf[0] (decoding never writes ahead of where it reads). HS_ERR_MALFORMED on a 0x00 or a
 * code byte pointing past the end. */
HS_MUST_CHECK hs_status_t hs_cobs_decode_inplace(uint8_t *buf, size_t len, size_t *out_len);

#endif /* HS_COBS_H */
