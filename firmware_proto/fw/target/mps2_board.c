/*
 * The board under the firmware core in QEMU's mps2-an385 (hs_board.h): the CMSDK peripherals QEMU models.
 *
 * - UART0: the protocol link (QEMU's first -serial: a pty or a socket), receive and transmit interrupts.
 * - TIMER0 runs free at the 25 MHz system clock: the microsecond clock and the load figures' ticks. Run
 *   with -icount shift=0, QEMU executes one instruction per nanosecond of emulated time, so a tick is 40
 *   instructions: that is how the load figures count instructions.
 * - TIMER1 is the one-shot that wakes the CPU from WFI for the core's next event.
 * - The CMSDK watchdog resets the board when the main loop stops feeding it (its first expiry raises NMI,
 *   which resets at once).
 * - The command line (semihosting-config arg=...): [--sensors FILE] [--uid HEX32] [--load] [--hang-at-s S].
 *   --hang-at-s makes the main loop hang (interrupts off, spinning) S seconds after power-on, once: the
 *   watchdog's test. The flag that it happened survives the reset, like the flash slots.
 */
#include <string.h>

#include "hs_board.h"
#include "hs_messages.h"
#include "hs_rxq.h"
#include "mps2.h"
#include "semihost.h"

#define TIMER0_CTRL REG32(0x40000000u)
#define TIMER0_VALUE REG32(0x40000004u)
#define TIMER0_RELOAD REG32(0x40000008u)
#define TIMER1_CTRL REG32(0x40001000u)
#define TIMER1_VALUE REG32(0x40001004u)
#define TIMER1_RELOAD REG32(0x40001008u)
#define TIMER1_INT REG32(0x4000100Cu)
#define TIMER_CTRL_EN 0x1u
#define TIMER_CTRL_INTEN 0x8u
#define IRQ_TIMER1 9u

#define WDOG_LOAD REG32(0x40008000u)
#define WDOG_CTRL REG32(0x40008008u)
#define WDOG_INTCLR REG32(0x4000800Cu)
#define WDOG_LOCK REG32(0x40008C00u)
#define WDOG_UNLOCK_KEY 0x1ACCE551u
#define WDOG_CTRL_INTEN 0x1u
#define WDOG_CTRL_RESEN 0x2u
#define WDOG_TIMEOUT_TICKS (MPS2_SYSCLK_HZ / 2u) /* 0.5 s to NMI (the reset) without a feed */

#define UART_BAUDDIV (MPS2_SYSCLK_HZ / 115200u)
#define WAKE_MAX_US 1000000u
#define HANG_DONE (*(volatile uint32_t *)0x00010004u) /* beside mps2_hal.c's flash mark: kept across reset */
#define HANG_DONE_VALUE 0x48414E47u                    /* "HANG" */
#define CMDLINE_BYTES 512u

void Reset_Handler(void);
void Default_Handler(void);
void NMI_Handler(void);
void UART0_RX_Handler(void);
void UART0_TX_Handler(void);
void TIMER1_Handler(void);

mps2_options_t mps2_options;

static const hs_fw_config_t fw_config = {
    300000u, /* boot_us: as the LPC1768 build */
    "qemu-mps2-an385",
    HS_CAPABILITY_TRANSACTIONS | HS_CAPABILITY_FLASH_SAVE | HS_CAPABILITY_DEVICE_FILTER |
        HS_CAPABILITY_TEMPERATURE | HS_CAPABILITY_LOG_FRAMES | HS_CAPABILITY_REBOOT |
        HS_CAPABILITY_SIMULATED, /* an emulated CPU fed with recorded or modelled samples */
    0.0f,
};

static hs_rxq_t rxq;

static uint32_t clock_ticks; /* TIMER0 ticks already counted into clock_us */
static uint64_t clock_us;

/* -- command line --------------------------------------------------------------------------------- */

static char cmdline[CMDLINE_BYTES];

static void usage_exit(const char *what)
{
    semihost_write0("hs_fw_mps2: ");
    semihost_write0(what);
    semihost_write0("\nusage: hs_fw_mps2 [--sensors FILE] [--uid HEX32] [--load] [--hang-at-s S]\n");
    semihost_exit(1u);
}

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

static void parse_uid(const char *hex)
{
    unsigned i;
    if (strlen(hex) != 32u) {
        usage_exit("--uid wants 32 hex digits");
    }
    for (i = 0; i < 16u; ++i) {
        int hi = hex_digit(hex[2u * i]), lo = hex_digit(hex[2u * i + 1u]);
        if (hi < 0 || lo < 0) {
            usage_exit("--uid wants 32 hex digits");
        }
        mps2_options.uid[i] = (uint8_t)(hi * 16 + lo);
    }
}

static uint64_t parse_seconds_us(const char *text)
{
    uint64_t s = 0u;
    const char *p = text;
    if (*p == '\0') {
        usage_exit("--hang-at-s wants whole seconds");
    }
    for (; *p != '\0'; ++p) {
        if (*p < '0' || *p > '9' || s > 86400u) {
            usage_exit("--hang-at-s wants whole seconds (at most a day)");
        }
        s = s * 10u + (uint64_t)(*p - '0');
    }
    return s * 1000000u;
}

/* The arguments QEMU joined with spaces; a path with a space in it cannot be told apart. */
static void parse_cmdline(void)
{
    static const uint8_t default_uid[16] = {'H', 'S', 'Q', 'E', 'M', 'U', 'M', 'P', 'S', '2', 'A', 'N', '3', '8', '5', 1};
    char *p = cmdline;
    char *args[16];
    unsigned n = 0, i;
    memcpy(mps2_options.uid, default_uid, sizeof default_uid);
    if (!semihost_cmdline(cmdline, sizeof cmdline)) {
        return;
    }
    while (*p != '\0' && n < sizeof args / sizeof args[0]) {
        while (*p == ' ') {
            *p++ = '\0';
        }
        if (*p == '\0') {
            break;
        }
        args[n++] = p;
        while (*p != '\0' && *p != ' ') {
            ++p;
        }
    }
    for (i = 1; i < n; ++i) { /* args[0] is the program's name */
        const char *v = i + 1u < n ? args[i + 1u] : NULL;
        if (strcmp(args[i], "--load") == 0) {
            mps2_options.load = 1;
        } else if (strcmp(args[i], "--sensors") == 0 && v != NULL) {
            mps2_options.sensors = v;
            ++i;
        } else if (strcmp(args[i], "--hang-at-s") == 0 && v != NULL) {
            mps2_options.hang_at_us = parse_seconds_us(v);
            ++i;
        } else if (strcmp(args[i], "--uid") == 0 && v != NULL) {
            parse_uid(v);
            ++i;
        } else {
            usage_exit(args[i]);
        }
    }
}

/* -- bring-up ------------------------------------------------------------------------------------- */

void hs_board_init(void)
{
    parse_cmdline();
    TIMER0_CTRL = 0u;
    TIMER0_RELOAD = 0xFFFFFFFFu;
    TIMER0_VALUE = 0xFFFFFFFFu;
    TIMER0_CTRL = TIMER_CTRL_EN; /* free-running, no interrupt */
    TIMER1_CTRL = 0u;
    TIMER1_INT = 1u;
    cm3_irq_enable(IRQ_TIMER1);

    UART0_BAUDDIV = UART_BAUDDIV;
    UART0_CTRL = UART_CTRL_TXEN | UART_CTRL_RXEN | UART_CTRL_TXINTEN | UART_CTRL_RXINTEN;
    UART0_INT = UART_INT_TX | UART_INT_RX;
    cm3_irq_enable(IRQ_UART0_RX);
    cm3_irq_enable(IRQ_UART0_TX);

    WDOG_LOCK = WDOG_UNLOCK_KEY;
    WDOG_LOAD = WDOG_TIMEOUT_TICKS;
    WDOG_CTRL = WDOG_CTRL_INTEN | WDOG_CTRL_RESEN;
    WDOG_LOCK = 0u;
}

const hs_fw_config_t *hs_board_fw_config(void)
{
    return &fw_config;
}

/* -- time ----------------------------------------------------------------------------------------- */

uint32_t hs_board_ticks(void)
{
    return 0xFFFFFFFFu - TIMER0_VALUE; /* TIMER0 counts down from its reload */
}

/* Main loop only (not reentrant); it runs at least every second, far within TIMER0's 171 s wrap. */
uint64_t hs_board_now_us(void)
{
    uint32_t elapsed = hs_board_ticks() - clock_ticks;
    uint32_t us = elapsed / MPS2_TICKS_PER_US;
    clock_ticks += us * MPS2_TICKS_PER_US;
    clock_us += us;
    return clock_us;
}

bool hs_board_wake_after(uint64_t delay_us)
{
    uint32_t ticks = (uint32_t)(delay_us > WAKE_MAX_US ? WAKE_MAX_US : delay_us) * MPS2_TICKS_PER_US;
    TIMER1_CTRL = 0u;
    TIMER1_INT = 1u;
    TIMER1_RELOAD = 0xFFFFFFFFu;
    TIMER1_VALUE = ticks > 0u ? ticks : 1u;
    TIMER1_CTRL = TIMER_CTRL_EN | TIMER_CTRL_INTEN;
    return true; /* a down-counter: it fires even when armed late */
}

void TIMER1_Handler(void)
{
    TIMER1_CTRL = 0u; /* one shot */
    TIMER1_INT = 1u;
}

static char *put_u32(char *p, uint32_t v);
static char *put_str(char *p, const char *s);

/* --hang-at-s: a main loop stuck for good, as a driver spinning on a dead bus would be without its timeouts */
static void hang_if_asked(uint64_t now_us)
{
    if (mps2_options.hang_at_us != 0u && now_us >= mps2_options.hang_at_us && HANG_DONE != HANG_DONE_VALUE) {
        char line[80];
        char *p = line;
        HANG_DONE = HANG_DONE_VALUE;
        /* the boot that hangs by its id: the test knows the watchdog's reset by the next boot's id, which
         * counts on from it, whatever the host's load did to the timing */
        p = put_str(p, "hs_fw_mps2: main loop hangs (--hang-at-s), boot_id ");
        p = put_u32(p, cm3_boot_id());
        p = put_str(p, "\n");
        *p = '\0';
        semihost_write0(line);
        cm3_irq_off();
        for (;;) {
        }
    }
}

bool hs_board_rx_pending(void)
{
    return !hs_rxq_empty(&rxq);
}

/* -- UART ----------------------------------------------------------------------------------------- */

void UART0_RX_Handler(void)
{
    UART0_INT = UART_INT_RX;
    while ((UART0_STATE & UART_STATE_RXFULL) != 0u) {
        hs_rxq_put(&rxq, (uint8_t)UART0_DATA);
    }
}

size_t hs_board_rx_take(uint8_t *dst, size_t max)
{
    return hs_rxq_take(&rxq, dst, max);
}

void UART0_TX_Handler(void)
{
    UART0_INT = UART_INT_TX;
    hs_main_tx_ready();
}

void hs_board_tx_hold(void)
{
    cm3_irq_disable(IRQ_UART0_TX);
}

void hs_board_tx_release(void)
{
    cm3_irq_enable(IRQ_UART0_TX);
}

/* -- watchdog and load ---------------------------------------------------------------------------- */

void hs_board_watchdog_feed(void)
{
    hang_if_asked(hs_board_now_us());
    WDOG_LOCK = WDOG_UNLOCK_KEY; /* every register but LOCK is write-protected */
    WDOG_INTCLR = 1u;            /* clears the interrupt and reloads the count */
    WDOG_LOCK = 0u;
}

void NMI_Handler(void)
{
    semihost_write0("hs_fw_mps2: watchdog reset\n");
    cm3_system_reset(); /* the watchdog's first expiry: the main loop is stuck */
}

static char *put_u32(char *p, uint32_t v)
{
    char digits[10];
    unsigned n = 0;
    do {
        digits[n++] = (char)('0' + v % 10u);
        v /= 10u;
    } while (v != 0u);
    while (n > 0u) {
        *p++ = digits[--n];
    }
    return p;
}

static char *put_str(char *p, const char *s)
{
    while (*s != '\0') {
        *p++ = *s++;
    }
    return p;
}

void hs_board_load_report(uint32_t periods, uint32_t busy_ticks, uint32_t core_ticks, uint32_t max_period_ticks,
                          int streaming, uint32_t stack_bytes)
{
    char line[192];
    char *p = line;
    if (!mps2_options.load) {
        return;
    }
    p = put_str(p, "load periods=");
    p = put_u32(p, periods);
    p = put_str(p, " busy_ticks=");
    p = put_u32(p, busy_ticks);
    p = put_str(p, " core_ticks=");
    p = put_u32(p, core_ticks);
    p = put_str(p, " max_period_ticks=");
    p = put_u32(p, max_period_ticks);
    p = put_str(p, " tick_ns=40 streaming=");
    p = put_u32(p, streaming ? 1u : 0u);
    p = put_str(p, " stack_bytes=");
    p = put_u32(p, stack_bytes);
    p = put_str(p, "\n");
    *p = '\0';
    semihost_write0(line);
}

/* -- vectors -------------------------------------------------------------------------------------- */
extern uint32_t _estack;
typedef void (*vector_t)(void);

#define IRQ(n) [16 + (n)]
__attribute__((section(".isr_vector"), used)) static const vector_t vectors[16 + 32] = {
    [0] = (vector_t)(uintptr_t)&_estack,
    [1] = Reset_Handler,
    [2] = NMI_Handler,
    [3] = Default_Handler, /* HardFault */
    [4] = Default_Handler,
    [5] = Default_Handler,
    [6] = Default_Handler,
    [11] = Default_Handler, /* SVCall */
    [12] = Default_Handler,
    [14] = Default_Handler, /* PendSV */
    [15] = Default_Handler, /* SysTick */
    IRQ(IRQ_UART0_RX) = UART0_RX_Handler,
    IRQ(IRQ_UART0_TX) = UART0_TX_Handler,
    IRQ(IRQ_TIMER1) = TIMER1_Handler,
};
