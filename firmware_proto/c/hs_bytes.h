/*
 * hilstation protocol: bounded little-endian readers and writers over caller-owned buffers.
 *
 * Both keep a sticky status: after the first error every further call does nothing, so a codec can
 * write or read all fields and check the status once at the end (as nanopb does).
 * A reader past the end of its buffer yields zeros and stays HS_OK: that is the protocol's rule for
 * a short tail (a payload from an older minor version).
 */
#ifndef HS_BYTES_H
#define HS_BYTES_H

#include <stddef.h>
#include <stdint.h>
#include "hs_status.h"

typedef struct {
    uint8_t *buf;
    size_t cap;
    size_t len;
    hs_status_t status;
} hs_writer_t;

typedef struct {
    const uint8_t *buf;
    size_t len;
    size_t pos;
    hs_status_t status;
} hs_reader_t;

void hs_writer_init(hs_writer_t *w, uint8_t *buf, size_t cap);
HS_MUST_CHECK hs_status_t hs_writer_finish(const hs_writer_t *w, size_t *len);
void hs_put_u8(hs_writer_t *w, uint8_t v);
void hs_put_u16(hs_writer_t *w, uint16_t v);
void hs_put_u32(hs_writer_t *w, uint32_t v);
void hs_put_u64(hs_writer_t *w, uint64_t v);
void hs_put_i16(hs_writer_t *w, int16_t v);
void hs_put_i32(hs_writer_t *w, int32_t v);
void hs_put_f32(hs_writer_t *w, float v);
void hs_put_bytes(hs_writer_t *w, const uint8_t *src, size_t n);
/* NUL-padded to `size`; HS_ERR_RANGE if strlen(src) > size. */
void hs_put_str(hs_writer_t *w, const char *src, size_t size);
/* u8 length then the bytes; HS_ERR_RANGE if len > max. */
void hs_put_vstr(hs_writer_t *w, const char *src, uint8_t len, size_t max);

void hs_reader_init(hs_reader_t *r, const uint8_t *buf, size_t len);
uint8_t hs_get_u8(hs_reader_t *r);
uint16_t hs_get_u16(hs_reader_t *r);
uint32_t hs_get_u32(hs_reader_t *r);
uint64_t hs_get_u64(hs_reader_t *r);
int16_t hs_get_i16(hs_reader_t *r);
int32_t hs_get_i32(hs_reader_t *r);
float hs_get_f32(hs_reader_t *r);
void hs_get_bytes(hs_reader_t *r, uint8_t *dst, size_t n);
/* Reads `size` bytes into dst[size + 1], NUL-terminated at the first NUL or at size. */
void hs_get_str(hs_reader_t *r, char *dst, size_t size);
/* Reads a u8 length and the bytes into dst[max + 1]; HS_ERR_MALFORMED if the length exceeds max or the
 * bytes left. Absent entirely (short tail): an empty string. */
void hs_get_vstr(hs_reader_t *r, char *dst, uint8_t *len, size_t max);

/* Little-endian load/store helpers used by the frame codec. */
uint16_t hs_load_u16(const uint8_t *p);
uint32_t hs_load_u32(const uint8_t *p);
void hs_store_u16(uint8_t *p, uint16_t v);
void hs_store_u32(uint8_t *p, uint32_t v);

#endif /* HS_BYTES_H */
