/*
 * The board under the firmware core on the mbed LPC1768 (hs_board.h). Registers are the LPC17xx user
 * manual's (UM10360); the clock set-up is the one the mbed's own start-up code makes.
 *
 * - Clock: the 12 MHz crystal through PLL0 (M = 12, N = 1: 288 MHz) divided by 3, CCLK 96 MHz, with the
 *   flash accelerator at 5 clocks. Every wait is bounded: a crystal that does not start gives PLL0 the 4 MHz
 *   internal oscillator instead, and the UART's divider follows the clock reached, so the board answers.
 * - UART0 (P0.2 TXD0, P0.3 RXD0): the mbed interface chip's USB serial port, 115200 8N1; the receive FIFO
 *   interrupts at 8 bytes or on its character timeout, the transmit interrupt refills the 16-byte FIFO from
 *   the core's ring.
 * - TIMER0 counts microseconds (the clock, the I2C timeouts); match 0 wakes the CPU for the core's next
 *   event, so sampling runs at the sample_rate_divider's rate.
 * - The watchdog (internal RC oscillator, independent of the PLL) resets the part when the main loop has
 *   not fed it for 2 s: longer than a flash sector erase (about 100 ms with interrupts off).
 * - The cycle counter (DWT CYCCNT) measures the load; nothing on this board prints it.
 */
#include "cm3.h"
#include "hs_board.h"
#include "hs_messages.h"
#include "hs_rxq.h"
#include "lpc1768_board.h"

/* system control (UM10360 chapter 4) */
#define FLASHCFG REG32(0x400FC000u)
#define PLL0CON REG32(0x400FC080u)
#define PLL0CFG REG32(0x400FC084u)
#define PLL0STAT REG32(0x400FC088u)
#define PLL0FEED REG32(0x400FC08Cu)
#define CCLKCFG REG32(0x400FC104u)
#define CLKSRCSEL REG32(0x400FC10Cu)
#define SCS REG32(0x400FC1A0u)
#define PCLKSEL0 REG32(0x400FC1A8u)
#define PCONP REG32(0x400FC0C4u)
#define SCS_OSCEN (1u << 5)
#define SCS_OSCSTAT (1u << 6)
#define PLL0STAT_ENABLED (1u << 24)
#define PLL0STAT_CONNECTED (1u << 25)
#define PLL0STAT_LOCKED (1u << 26)
#define PCONP_TIM0 (1u << 1)
#define PCONP_UART0 (1u << 3)
#define FLASHCFG_5_CLOCKS 0x403Au /* FLASHTIM = 4 (up to 100 MHz), reserved bits as at reset */
#define IRC_HZ 4000000u
#define PLL_HZ 96000000u
#define WAIT_LOOPS 2000000u /* about half a second on the 4 MHz oscillator */

/* pins */
#define PINSEL0 REG32(0x4002C000u)

/* UART0 */
#define U0RBR REG32(0x4000C000u)
#define U0THR REG32(0x4000C000u)
#define U0DLL REG32(0x4000C000u)
#define U0DLM REG32(0x4000C004u)
#define U0IER REG32(0x4000C004u)
#define U0IIR REG32(0x4000C008u)
#define U0FCR REG32(0x4000C008u)
#define U0LCR REG32(0x4000C00Cu)
#define U0LSR REG32(0x4000C014u)
#define U0FDR REG32(0x4000C028u)
#define LSR_RDR 0x01u
#define IER_RBR 0x01u
#define IER_THRE 0x02u
#define IIR_NONE 0x01u
#define IIR_ID(v) (((v) >> 1) & 0x7u)
#define IIR_THRE 1u
#define IIR_RDA 2u
#define IIR_RLS 3u
#define IIR_CTI 6u
#define IRQ_UART0 5u
#define BAUD 115200u

/* TIMER0 */
#define T0IR REG32(0x40004000u)
#define T0TCR REG32(0x40004004u)
#define T0TC REG32(0x40004008u)
#define T0PR REG32(0x4000400Cu)
#define T0MCR REG32(0x40004014u)
#define T0MR0 REG32(0x40004018u)
#define IRQ_TIMER0 1u
#define WAKE_MAX_US 1000000u

/* watchdog (UM10360 chapter 28) */
#define WDMOD REG32(0x40000000u)
#define WDTC REG32(0x40000004u)
#define WDFEED REG32(0x40000008u)
#define WDCLKSEL REG32(0x40000010u)
#define WDMOD_WDEN 0x1u
#define WDMOD_WDRESET 0x2u
#define WDT_TIMEOUT_US 2000000u /* the RC oscillator's 4 MHz / 4: one count per microsecond */

/* cycle counter (ARMv7-M debug) */
#define DEMCR REG32(0xE000EDFCu)
#define DWT_CTRL REG32(0xE0001000u)
#define DWT_CYCCNT REG32(0xE0001004u)
#define DEMCR_TRCENA (1u << 24)


void Reset_Handler(void);
void Default_Handler(void);
void UART0_IRQHandler(void);
void TIMER0_IRQHandler(void);

uint32_t lpc1768_cclk_hz = IRC_HZ;

static const hs_fw_config_t fw_config = {
    300000u, /* boot_us: sensor start-up (ITG-3200 needs 50 ms, the PLL and USB bridge the rest) */
    "mbed-LPC1768",
    HS_CAPABILITY_TRANSACTIONS | HS_CAPABILITY_FLASH_SAVE | HS_CAPABILITY_DEVICE_FILTER |
        HS_CAPABILITY_TEMPERATURE | HS_CAPABILITY_LOG_FRAMES | HS_CAPABILITY_REBOOT, /* hardware: no SIMULATED */
    0.0f,
};

static hs_rxq_t rxq;

static uint32_t clock_ticks;
static uint64_t clock_us;

/* -- clock ---------------------------------------------------------------------------------------- */

static void pll0_feed(void)
{
    PLL0FEED = 0xAAu;
    PLL0FEED = 0x55u;
}

static int wait_set(volatile uint32_t *reg, uint32_t mask)
{
    uint32_t n;
    for (n = 0; n < WAIT_LOOPS; ++n) {
        if ((*reg & mask) == mask) {
            return 1;
        }
    }
    return 0;
}

/* UM10360 4.5.13, the order PLL0 must be set up in. Returns the core clock it reached: 96 MHz from the
 * 12 MHz crystal (M = 12) or, should the crystal not start, from the 4 MHz RC oscillator (M = 36, 1% accurate:
 * good enough for the UART); the source clock itself if PLL0 does not lock. */
static uint32_t clock_init(void)
{
    uint32_t source_hz = IRC_HZ, m = 36u;
    if ((PLL0STAT & PLL0STAT_CONNECTED) != 0u) { /* a bootloader left it running: start from the IRC */
        PLL0CON = 1u;
        pll0_feed();
    }
    PLL0CON = 0u;
    pll0_feed();
    CCLKCFG = 0u;
    CLKSRCSEL = 0u; /* IRC */
    SCS = SCS_OSCEN;
    if (wait_set(&SCS, SCS_OSCSTAT)) {
        CLKSRCSEL = 1u; /* the main oscillator: the mbed's 12 MHz crystal */
        source_hz = 12000000u;
        m = 12u;
    }
    PLL0CFG = m - 1u; /* N - 1 = 0: Fcco = 2 * M * source = 288 MHz */
    pll0_feed();
    PLL0CON = 1u; /* enable */
    pll0_feed();
    if (!wait_set(&PLL0STAT, PLL0STAT_LOCKED)) {
        return source_hz;
    }
    CCLKCFG = 2u;                 /* 288 / 3 = 96 MHz once connected */
    FLASHCFG = FLASHCFG_5_CLOCKS; /* before the clock goes up */
    PLL0CON = 3u;                 /* enable and connect */
    pll0_feed();
    if (!wait_set(&PLL0STAT, PLL0STAT_ENABLED | PLL0STAT_CONNECTED)) {
        return source_hz / 3u; /* not connected: the source through the divider */
    }
    return PLL_HZ;
}

/* -- bring-up ------------------------------------------------------------------------------------- */

static void uart0_init(uint32_t pclk_hz)
{
    uint32_t divisor = (pclk_hz + 8u * BAUD) / (16u * BAUD); /* 96 MHz: 52, 115,385 baud (+0.16%) */
    uint32_t fdr = 0x10u;                                     /* MULVAL 1, DIVADDVAL 0: no fraction */
    if (divisor < 8u) { /* a slow clock (PLL0 did not lock): the fractional divider, 12 MHz -> 6 x 13/12 */
        divisor = pclk_hz / (16u * BAUD) > 0u ? pclk_hz / (16u * BAUD) : 1u;
        fdr = (12u << 4) | 1u; /* MULVAL 12, DIVADDVAL 1; the manual wants DLL >= 3 with a fraction */
    }
    PCONP |= PCONP_UART0;
    PINSEL0 = (PINSEL0 & ~0xF0u) | 0x50u; /* P0.2 TXD0, P0.3 RXD0 (function 1) */
    U0LCR = 0x83u;                        /* 8N1, divisor latch open */
    U0DLL = divisor & 0xFFu;
    U0DLM = (divisor >> 8) & 0xFFu;
    U0FDR = fdr;
    U0LCR = 0x03u;
    U0FCR = 0x87u; /* FIFOs on and cleared, receive interrupt at 8 bytes */
    U0IER = IER_RBR | IER_THRE;
    cm3_irq_enable(IRQ_UART0);
}

static void timer0_init(uint32_t pclk_hz)
{
    PCONP |= PCONP_TIM0;
    T0TCR = 2u; /* reset */
    T0PR = pclk_hz / 1000000u - 1u;
    T0MCR = 1u; /* interrupt on MR0 */
    T0IR = 0x3Fu;
    T0TCR = 1u;
    cm3_irq_enable(IRQ_TIMER0);
}

static void watchdog_init(void)
{
    WDCLKSEL = 0u; /* the internal RC oscillator */
    WDTC = WDT_TIMEOUT_US;
    WDMOD = WDMOD_WDEN | WDMOD_WDRESET;
    hs_board_watchdog_feed(); /* the first feed starts it */
}

void hs_board_init(void)
{
    /* before PLL0 is connected (LPC176x errata PCLKSELx.1): TIMER0 at CCLK / 4 (bits 3:2 = 0), UART0 at CCLK */
    PCLKSEL0 = (PCLKSEL0 & ~0xFCu) | (1u << 6);
    lpc1768_cclk_hz = clock_init();
    timer0_init(lpc1768_cclk_hz / 4u);
    uart0_init(lpc1768_cclk_hz);
    DEMCR |= DEMCR_TRCENA;
    DWT_CYCCNT = 0u;
    DWT_CTRL |= 1u;
    watchdog_init();
}

const hs_fw_config_t *hs_board_fw_config(void)
{
    return &fw_config;
}

/* -- time ----------------------------------------------------------------------------------------- */

uint32_t hs_board_ticks(void)
{
    return DWT_CYCCNT;
}

/* Main loop only; it runs at least every second, far within TIMER0's 71-minute wrap. */
uint64_t hs_board_now_us(void)
{
    uint32_t t = T0TC;
    clock_us += (uint32_t)(t - clock_ticks);
    clock_ticks = t;
    return clock_us;
}

void TIMER0_IRQHandler(void)
{
    T0IR = 1u; /* MR0: the wake-up */
}

bool hs_board_wake_after(uint64_t delay_us)
{
    T0MR0 = T0TC + (uint32_t)(delay_us > WAKE_MAX_US ? WAKE_MAX_US : delay_us);
    T0IR = 1u;
    return (int32_t)(T0MR0 - T0TC) > 0;
}

bool hs_board_rx_pending(void)
{
    return !hs_rxq_empty(&rxq);
}

/* -- UART ----------------------------------------------------------------------------------------- */

void UART0_IRQHandler(void)
{
    uint32_t iir;
    while (((iir = U0IIR) & IIR_NONE) == 0u) { /* reading IIR clears a THRE interrupt */
        switch (IIR_ID(iir)) {
        case IIR_RDA:
        case IIR_CTI:
            while ((U0LSR & LSR_RDR) != 0u) {
                hs_rxq_put(&rxq, (uint8_t)U0RBR);
            }
            break;
        case IIR_THRE:
            hs_main_tx_ready();
            break;
        default: /* IIR_RLS: a framing or overrun error, cleared by reading LSR; the frame CRC catches it */
            (void)U0LSR;
            break;
        }
    }
}

size_t hs_board_rx_take(uint8_t *dst, size_t max)
{
    return hs_rxq_take(&rxq, dst, max);
}

void hs_board_tx_hold(void)
{
    cm3_irq_disable(IRQ_UART0);
}

void hs_board_tx_release(void)
{
    cm3_irq_enable(IRQ_UART0);
}

/* -- watchdog, load ------------------------------------------------------------------------------- */

void hs_board_watchdog_feed(void)
{
    uint32_t primask;
    __asm volatile("mrs %0, primask" : "=r"(primask));
    cm3_irq_off(); /* the two writes must not be split by another APB access */
    WDFEED = 0xAAu;
    WDFEED = 0x55u;
    if ((primask & 1u) == 0u) {
        cm3_irq_on();
    }
}

void hs_board_load_report(uint32_t periods, uint32_t busy_ticks, uint32_t core_ticks, uint32_t max_period_ticks,
                          int streaming, uint32_t stack_bytes)
{
    (void)periods; /* measured on the emulated board (mps2_board.c); nothing here prints it */
    (void)busy_ticks;
    (void)core_ticks;
    (void)max_period_ticks;
    (void)streaming;
    (void)stack_bytes;
}

/* -- vectors -------------------------------------------------------------------------------------- */
extern uint32_t _estack;
typedef void (*vector_t)(void);

#define IRQ(n) [16 + (n)]
/* Entry 7 is the boot ROM's checksum (the 8 first words sum to 0): gen/lpc_checksum.py fills it into the
 * .bin that `make lpc1768-bin` writes. */
__attribute__((section(".isr_vector"), used)) static const vector_t vectors[16 + 35] = {
    [0] = (vector_t)(uintptr_t)&_estack,
    [1] = Reset_Handler,
    [2] = Default_Handler, /* NMI */
    [3] = Default_Handler, /* HardFault: the watchdog resets */
    [4] = Default_Handler,
    [5] = Default_Handler,
    [6] = Default_Handler,
    [11] = Default_Handler,
    [12] = Default_Handler,
    [14] = Default_Handler,
    [15] = Default_Handler,
    IRQ(IRQ_TIMER0) = TIMER0_IRQHandler,
    IRQ(IRQ_UART0) = UART0_IRQHandler,
};
