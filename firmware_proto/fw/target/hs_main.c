/*
 * The firmware's main loop on a Cortex-M3 board, the same for the LPC1768 and the emulated mps2-an385:
 * reset handler (.data copied, .bss cleared), the core run between sleeps, its transmit ring drained by the
 * UART's interrupt, and the load it puts on the CPU measured as it runs.
 *
 * Each pass: feed the watchdog; with the transmit interrupt held off, run the core up to now (samples,
 * STATUS, timeouts), hand it what the UART received and start the transmitter; then sleep until the core's
 * next event or the next received byte. The transmit interrupt keeps the UART busy while the CPU sleeps.
 */
#include <stdint.h>
#include <string.h>

#include "cm3.h"
#include "hs_board.h"
#include "hs_fw.h"
#include "hs_messages.h"

/* hs_frame.c accepts a wrong CRC in a fuzzing build: never in something that talks to a host */
#ifdef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION
#error "FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION is for the fuzz/ targets only, not for a firmware image"
#endif

#define RX_CHUNK_BYTES 64u
#define LOAD_PERIODS 100u /* load figures are summed over this many sample periods */

int main(void);
void Reset_Handler(void);
void Default_Handler(void);

static hs_fw_t fw;

/* Load accounting: a period runs from one sample's pass to the next one's, so it holds the sample's
 * work and the transmit interrupts that send its frame. */
typedef struct {
    uint32_t periods;
    uint32_t busy_ticks;   /* awake, in all */
    uint32_t core_ticks;   /* of which in the core (hs_fw_poll/rx/drain) */
    uint32_t period_ticks; /* awake in the current period */
    uint32_t max_period_ticks;
    uint32_t produced; /* samples_produced at the last pass */
} load_t;

static load_t load;

/* -- stack high-water: painted at reset, the untouched part found again ---------------------------- */
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
#define STACK_PAINT 0xA5A5A5A5u

static void paint_stack(void)
{
    uint32_t *p = &_ebss;
    uint32_t *sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    while (p < sp - 16) { /* 64 bytes below this frame stay untouched */
        *p++ = STACK_PAINT;
    }
}

/* Bytes of stack ever used since reset: from the top down to the deepest word that lost its paint. */
static uint32_t stack_used_bytes(void)
{
    const uint32_t *p = &_ebss;
    while (p < &_estack && *p == STACK_PAINT) {
        ++p;
    }
    return (uint32_t)((uintptr_t)&_estack - (uintptr_t)p);
}

void hs_main_tx_ready(void)
{
    hs_fw_tx_drain(&fw);
}

static void account(uint32_t pass_busy, uint32_t pass_core)
{
    uint32_t produced = fw.counters.samples_produced;
    if (produced != load.produced) { /* this pass made a sample: the previous period is complete */
        uint32_t n = produced - load.produced;
        load.produced = produced;
        if (load.period_ticks > load.max_period_ticks) {
            load.max_period_ticks = load.period_ticks;
        }
        load.period_ticks = 0u;
        load.periods += n;
        if (load.periods >= LOAD_PERIODS) {
            hs_board_load_report(load.periods, load.busy_ticks, load.core_ticks, load.max_period_ticks,
                                 (fw.streams & HS_STREAM_MASK_SAMPLE) != 0u, stack_used_bytes());
            load.periods = 0u;
            load.busy_ticks = 0u;
            load.core_ticks = 0u;
            load.max_period_ticks = 0u;
        }
    }
    load.period_ticks += pass_busy;
    load.busy_ticks += pass_busy;
    load.core_ticks += pass_core;
}

/* Sleeps (WFI) until at_us, or until a byte is received, whichever is first; interrupts (transmit among
 * them) run meanwhile, each then back to sleep. Returns the ticks spent in WFI. */
static uint32_t sleep_until(uint64_t at_us)
{
    uint32_t asleep = 0u;
    cm3_irq_off(); /* WFI still wakes on an interrupt that comes between the check and the WFI */
    for (;;) {
        uint64_t now = hs_board_now_us();
        uint32_t t0;
        if (hs_board_rx_pending() || now >= at_us || !hs_board_wake_after(at_us - now)) {
            break;
        }
        t0 = hs_board_ticks();
        cm3_wfi();
        asleep += hs_board_ticks() - t0;
        cm3_irq_on(); /* the interrupt that woke us runs here */
        cm3_irq_off();
    }
    cm3_irq_on();
    return asleep;
}

int main(void)
{
    uint32_t pass_start;
    hs_board_init();
    hs_fw_init(&fw, hs_board_fw_config(), hs_board_now_us());
    pass_start = hs_board_ticks();
    for (;;) {
        uint8_t rx[RX_CHUNK_BYTES];
        size_t n;
        uint32_t core_done, asleep, pass_end;
        uint64_t now = hs_board_now_us();

        hs_board_watchdog_feed();
        hs_board_tx_hold();
        while (!hs_fw_poll(&fw, now)) {
        }
        while ((n = hs_board_rx_take(rx, sizeof rx)) > 0u) {
            hs_fw_rx(&fw, rx, n, now);
        }
        hs_fw_tx_drain(&fw); /* starts the transmitter; its interrupt takes over */
        core_done = hs_board_ticks();
        hs_board_tx_release();

        asleep = sleep_until(hs_fw_next_event_us(&fw));
        pass_end = hs_board_ticks();
        account(pass_end - pass_start - asleep, core_done - pass_start);
        pass_start = hs_board_ticks(); /* a load report (and its stack scan) is not the firmware's load */
    }
}

/* -- reset ----------------------------------------------------------------------------------------- */

void Reset_Handler(void)
{
    memcpy(&_sdata, &_sidata, (size_t)((uintptr_t)&_edata - (uintptr_t)&_sdata));
    memset(&_sbss, 0, (size_t)((uintptr_t)&_ebss - (uintptr_t)&_sbss));
    paint_stack();
    (void)main();
    for (;;) {
    }
}

/* Faults and unexpected interrupts stop here; the watchdog then resets the board. */
void Default_Handler(void)
{
    for (;;) {
    }
}
