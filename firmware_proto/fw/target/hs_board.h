/*
 * What the shared main loop (hs_main.c) needs of a Cortex-M3 board, beside the core's HAL (hs_hal.h):
 * clocks and peripherals brought up, a microsecond clock, the UART's receive queue, its transmit interrupt
 * held off while the main loop works on the core's ring, a sleep until the next event, the watchdog.
 *
 * Two boards implement it: lpc1768_board.c (the mbed LPC1768, the paper's board) and mps2_board.c (QEMU's
 * mps2-an385, the same core on an emulated Cortex-M3 with its sensor samples read from a file).
 */
#ifndef HS_BOARD_H
#define HS_BOARD_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hs_fw.h"

/* Clocks, UART (interrupts on), timers, watchdog. Called once, first thing after reset. */
void hs_board_init(void);

/* DEVICE_INFO and boot time of this board. */
const hs_fw_config_t *hs_board_fw_config(void);

/* Microseconds since reset, 64 bits (never wraps). */
uint64_t hs_board_now_us(void);

/* The board's raw cycle-ish counter and its rate, for the load figures (hs_main.c). */
uint32_t hs_board_ticks(void);

/* Takes up to max received bytes from the UART's receive queue (filled by its interrupt). */
size_t hs_board_rx_take(uint8_t *dst, size_t max);

/* Holds off / lets through the UART transmit interrupt, which drains the core's ring (hs_main_tx_ready):
 * the main loop holds it while it runs the core, so the ring has one writer at a time. */
void hs_board_tx_hold(void);
void hs_board_tx_release(void);

/* True when the receive queue holds a byte (read with interrupts off, by hs_main.c's sleep). */
bool hs_board_rx_pending(void);

/* Arms the timer that wakes the CPU from WFI delay_us from now (at most a second: the caller loops); false
 * when that moment has already passed while arming it. */
bool hs_board_wake_after(uint64_t delay_us);

/* Restarts the watchdog's count; the main loop calls it every pass, before it sleeps. */
void hs_board_watchdog_feed(void);

/* Load figures of the last `periods` sample periods (ticks as hs_board_ticks counts them): busy ticks in
 * all (interrupts included), of which in the core (sampling, filter chain, frames queued, requests), the
 * busiest period, and the deepest the stack has been since reset (bytes). A board may ignore them (the
 * LPC1768 does); the emulated one prints them when asked to (mps2_board.c). */
void hs_board_load_report(uint32_t periods, uint32_t busy_ticks, uint32_t core_ticks, uint32_t max_period_ticks,
                          int streaming, uint32_t stack_bytes);

/* Called by the board's UART interrupt when the transmitter takes more bytes (hs_main.c). */
void hs_main_tx_ready(void);

#endif /* HS_BOARD_H */
