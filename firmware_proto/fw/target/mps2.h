/*
 * QEMU's mps2-an385 (ARM MPS2 with the AN385 FPGA image, Cortex-M3 at 25 MHz; QEMU's hw/arm/mps2.c and the
 * CMSDK technical reference manual, ARM DDI0479): what the emulated board's two files share.
 */
#ifndef HS_MPS2_H
#define HS_MPS2_H

#include <stdint.h>

#include "cm3.h"

#define MPS2_SYSCLK_HZ 25000000u
#define MPS2_TICKS_PER_US 25u

/* CMSDK APB UART0: QEMU's first -serial; RX interrupt 0, TX interrupt 1 */
#define UART0_DATA REG32(0x40004000u)
#define UART0_STATE REG32(0x40004004u)
#define UART0_CTRL REG32(0x40004008u)
#define UART0_INT REG32(0x4000400Cu) /* read: status; write 1: clear */
#define UART0_BAUDDIV REG32(0x40004010u)
#define UART_STATE_TXFULL 0x1u
#define UART_STATE_RXFULL 0x2u
#define UART_CTRL_TXEN 0x1u
#define UART_CTRL_RXEN 0x2u
#define UART_CTRL_TXINTEN 0x4u
#define UART_CTRL_RXINTEN 0x8u
#define UART_INT_TX 0x1u
#define UART_INT_RX 0x2u
#define IRQ_UART0_RX 0u
#define IRQ_UART0_TX 1u

/* What the command line (semihosting-config arg=...) asked for; parsed by mps2_board.c. */
typedef struct {
    const char *sensors; /* record file, or NULL: a level board at rest */
    uint8_t uid[16];
    int load;            /* print the load figures (hs_board_load_report) */
    uint64_t hang_at_us; /* 0, or when the main loop hangs (the watchdog's test) */
} mps2_options_t;

extern mps2_options_t mps2_options;

/* The sensor feed: opens mps2_options.sensors (called by hs_hal_sensors_init). */
void mps2_feed_open(void);

#endif /* HS_MPS2_H */
