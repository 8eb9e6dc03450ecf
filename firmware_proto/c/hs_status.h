/* hilstation protocol: status codes returned by every codec function. */
#ifndef HS_STATUS_H
#define HS_STATUS_H

typedef enum {
    HS_OK = 0,
    HS_ERR_BUFFER = 1,       /* the caller's buffer is too small */
    HS_ERR_MALFORMED = 2,    /* a payload cannot be decoded (a string length past the end) */
    HS_ERR_RANGE = 3,        /* a value does not fit its field (string too long) */
    HS_ERR_UNKNOWN_TYPE = 4, /* no such message type */
    HS_ERR_ARGUMENT = 5      /* a NULL pointer or an impossible length */
} hs_status_t;

/* On the declaration of every function that returns an hs_status_t: a caller that ignores the status gets a
 * warning, an error under the builds' -Werror (nanopb's checkreturn). GCC and clang; empty elsewhere. A call
 * whose status is known to be HS_OK, or does not matter, says why where it drops it (GCC warns even through a
 * cast to void, so the status is tested). */
#if defined(__GNUC__) || defined(__clang__)
#define HS_MUST_CHECK __attribute__((warn_unused_result))
#else
#define HS_MUST_CHECK
#endif

#endif /* HS_STATUS_H */
