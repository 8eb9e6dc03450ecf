/*
 * The UART's receive queue on a Cortex-M3 board: the receive interrupt puts bytes in, the main loop takes
 * them out. One writer per index (head: the interrupt, tail: the main loop) and 32-bit accesses, so it needs
 * no lock. A byte that finds it full is lost, as a UART overrun loses it; the frame's CRC catches that.
 */
#ifndef HS_RXQ_H
#define HS_RXQ_H

#include <stddef.h>
#include <stdint.h>

#define HS_RXQ_BYTES 256u /* a power of two */

typedef struct {
    uint8_t buf[HS_RXQ_BYTES];
    volatile uint32_t head, tail;
} hs_rxq_t;

/* From the receive interrupt. */
static inline void hs_rxq_put(hs_rxq_t *q, uint8_t byte)
{
    uint32_t head = q->head;
    if (head - q->tail < HS_RXQ_BYTES) {
        q->buf[head % HS_RXQ_BYTES] = byte;
        q->head = head + 1u;
    }
}

static inline int hs_rxq_empty(const hs_rxq_t *q)
{
    return q->head == q->tail;
}

/* From the main loop: up to max bytes, the count taken. */
static inline size_t hs_rxq_take(hs_rxq_t *q, uint8_t *dst, size_t max)
{
    size_t n = 0;
    uint32_t tail = q->tail;
    while (n < max && tail != q->head) {
        dst[n++] = q->buf[tail % HS_RXQ_BYTES];
        ++tail;
    }
    q->tail = tail;
    return n;
}

#endif /* HS_RXQ_H */
