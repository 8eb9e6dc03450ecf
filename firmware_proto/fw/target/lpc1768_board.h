/* What lpc1768_board.c tells the rest of the LPC1768 port. */
#ifndef LPC1768_BOARD_H
#define LPC1768_BOARD_H

#include <stdint.h>

/* The core clock the start-up reached: 96 MHz, or the oscillator it fell back to (IAP needs it in kHz). */
extern uint32_t lpc1768_cclk_hz;

#endif /* LPC1768_BOARD_H */
