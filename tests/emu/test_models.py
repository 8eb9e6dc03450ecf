"""The peripheral models' rules, register by register, as the manual gives them: what a HAL can get wrong
stops the run with the reason; what it gets right behaves as the part does (UM10360)."""

from __future__ import annotations

import pytest

from hilstation.emu.clock import Clock
from hilstation.emu.lpc1768.syscon import IRC_HZ, SystemControl
from hilstation.emu.lpc1768.timer0 import Timer0
from hilstation.emu.lpc1768.uart0 import Uart0
from hilstation.emu.lpc1768.wdt import Watchdog
from hilstation.emu.mmio import EmulatorError, UnmodelledAccessError

PLL0CON, PLL0CFG, PLL0STAT, PLL0FEED, CCLKCFG, CLKSRCSEL, SCS, FLASHCFG = 0x80, 0x84, 0x88, 0x8C, 0x104, 0x10C, 0x1A0, 0
LOCK = 1 << 26


def feed(s: SystemControl) -> None:
    s.write(PLL0FEED, 4, 0xAA, 0)
    s.write(PLL0FEED, 4, 0x55, 0)


def crystal_pll(s: SystemControl) -> None:
    """The HAL's sequence up to a locked, not yet connected PLL0 at 288 MHz from the crystal."""
    s.write(SCS, 4, 1 << 5, 0)
    assert s.read(SCS, 4, 0) & (1 << 6)  # the poll skips to the crystal's start
    s.write(CLKSRCSEL, 4, 1, 0)
    s.write(PLL0CFG, 4, 11, 0)
    feed(s)
    s.write(PLL0CON, 4, 1, 0)
    feed(s)
    assert s.read(PLL0STAT, 4, 0) & LOCK


def test_pll0_changes_take_effect_only_after_the_feed_sequence() -> None:
    s = SystemControl(Clock(IRC_HZ))
    s.write(SCS, 4, 1 << 5, 0)
    s.read(SCS, 4, 0)
    s.write(CLKSRCSEL, 4, 1, 0)
    s.write(PLL0CFG, 4, 11, 0)
    s.write(PLL0FEED, 4, 0xAA, 0)
    s.write(PLL0FEED, 4, 0x56, 0)  # a broken feed: nothing happens
    assert s.read(PLL0STAT, 4, 0) & 0x7FFF == 0
    feed(s)
    assert s.read(PLL0STAT, 4, 0) & 0x7FFF == 11


def test_the_clock_reaches_96_mhz_by_the_manuals_sequence() -> None:
    clock = Clock(IRC_HZ)
    s = SystemControl(clock)
    crystal_pll(s)
    s.write(CCLKCFG, 4, 2, 0)
    s.write(FLASHCFG, 4, 0x403A, 0)
    s.write(PLL0CON, 4, 3, 0)
    feed(s)
    assert s.cclk_hz() == pytest.approx(96e6) and clock.cclk_hz == pytest.approx(96e6)
    assert s.read(PLL0STAT, 4, 0) >> 24 & 3 == 3


@pytest.mark.parametrize(
    ("mistake", "message"),
    [
        ("connect before lock", "connected before it was enabled and locked"),
        ("flash too slow", "the flash cannot keep up"),
        ("divider 1 when connected", "CCLKCFG 1"),
        ("source changed while connected", "CLKSRCSEL changed while PLL0 is connected"),
        ("main oscillator not running", "before it is running"),
    ],
)
def test_a_clock_setup_the_manual_forbids_stops_the_run(mistake: str, message: str) -> None:
    s = SystemControl(Clock(IRC_HZ))
    with pytest.raises(EmulatorError, match=message):
        if mistake == "main oscillator not running":
            s.write(CLKSRCSEL, 4, 1, 0)
        if mistake == "connect before lock":
            s.write(PLL0CFG, 4, 35, 0)
            feed(s)
            s.write(CCLKCFG, 4, 2, 0)
            s.write(PLL0CON, 4, 3, 0)
            feed(s)
        crystal_pll(s)
        if mistake == "flash too slow":
            s.write(CCLKCFG, 4, 2, 0)
            s.write(PLL0CON, 4, 3, 0)  # FLASHCFG still at 4 clocks: 80 MHz at most
            feed(s)
        s.write(CCLKCFG, 4, 2, 0)
        s.write(FLASHCFG, 4, 0x403A, 0)
        s.write(PLL0CON, 4, 3, 0)
        feed(s)
        if mistake == "divider 1 when connected":
            s.write(CCLKCFG, 4, 1, 0)
        if mistake == "source changed while connected":
            s.write(CLKSRCSEL, 4, 0, 0)


def test_a_write_to_a_read_only_register_or_an_unknown_offset_is_refused() -> None:
    s = SystemControl(Clock(IRC_HZ))
    with pytest.raises(UnmodelledAccessError, match=r"write of read-only SYSCON\.PLL0STAT at 0x400FC088"):
        s.write(PLL0STAT, 4, 0, 0x1234)
    with pytest.raises(UnmodelledAccessError, match=r"read of write-only SYSCON.PLL0FEED .*\(PC 0x00001234\)"):
        s.read(PLL0FEED, 4, 0x1234)
    with pytest.raises(UnmodelledAccessError, match="unmodelled SYSCON register at 0x400FC180"):
        s.read(0x180, 4, 0)


def uart() -> tuple[Uart0, Clock, list[bytes]]:
    clock = Clock(96e6)
    s = SystemControl(clock)
    s.pclksel[0] = 1 << 6  # UART0 at CCLK
    s.cclk_hz = lambda: 96e6  # type: ignore[method-assign]  # as after the HAL's clock set-up
    sent: list[bytes] = []
    u = Uart0(clock, s, sent.append, 115200, lambda line: None)
    u.write(0x0C, 4, 0x83, 0)
    u.write(0x00, 4, 52, 0)  # DLL: 115,385 baud
    u.write(0x0C, 4, 0x03, 0)
    u.write(0x08, 4, 0x87, 0)  # FIFOs on, trigger at 8
    u.write(0x04, 4, 0x03, 0)
    return u, clock, sent


def test_uart_receive_interrupts_at_the_trigger_level_or_the_character_timeout() -> None:
    u, clock, _ = uart()
    u.receive(b"abc")
    clock.skip_to(clock.now_ns + 3.1 * u.char_ns())
    u.update()
    assert len(u.rx) == 3 and not u.irq_line()  # below the trigger, before the timeout
    clock.skip_to(clock.now_ns + 4.1 * u.char_ns())
    assert u.read(0x08, 4, 0) & 0x0F == 0b1100  # IIR: the character timeout
    assert bytes(u.read(0x00, 4, 0) for _ in range(3)) == b"abc" and not u.irq_line()
    u.receive(bytes(8))
    clock.skip_to(clock.now_ns + 8.1 * u.char_ns())
    assert u.read(0x08, 4, 0) & 0x0F == 0b0100  # receive data available


def test_uart_overrun_when_nobody_reads_and_the_thre_interrupt_when_the_fifo_empties() -> None:
    u, clock, sent = uart()
    u.receive(bytes(20))
    clock.skip_to(clock.now_ns + 21 * u.char_ns())
    u.update()
    assert u.overruns == 4 and u.read(0x14, 4, 0) & 0x02  # OE, cleared by the read
    assert not u.read(0x14, 4, 0) & 0x02
    for b in b"hi":
        u.write(0x00, 4, b, 0)
    clock.skip_to(clock.now_ns + 2.1 * u.char_ns())
    u.update()
    assert b"".join(sent) == b"hi"
    u.rx.clear()
    assert u.read(0x08, 4, 0) & 0x0F == 0b0010  # THRE, cleared by this read
    assert u.read(0x08, 4, 0) & 0x01


def test_timer0_counts_at_pclk_over_the_prescaler_and_flags_the_match() -> None:
    clock = Clock(96e6)
    s = SystemControl(clock)
    s.cclk_hz = lambda: 96e6  # type: ignore[method-assign]
    t = Timer0(clock, s)
    t.write(0x04, 4, 2, 0)
    t.write(0x0C, 4, 23, 0)  # 24 MHz / 24: a microsecond a count
    t.write(0x14, 4, 1, 0)
    t.write(0x18, 4, 1000, 0)
    t.write(0x04, 4, 1, 0)
    clock.skip_to(clock.now_ns + 999_500)
    assert t.read(0x08, 4, 0) == 999 and not t.irq_line()
    clock.skip_to(clock.now_ns + 1_000)
    assert t.irq_line() and t.read(0x08, 4, 0) == 1000
    t.write(0x00, 4, 1, 0)
    assert not t.irq_line()


def test_the_watchdog_resets_after_its_timeout_and_a_broken_feed_resets_at_once() -> None:
    clock = Clock(96e6)
    w = Watchdog(clock)
    w.write(0x04, 4, 2_000_000, 0)
    w.write(0x00, 4, 3, 0)
    w.write(0x08, 4, 0xAA, 0)
    w.write(0x08, 4, 0x55, 0)
    clock.skip_to(1.999e9)
    w.update()
    assert w.reset_request is None and 0 < w.read(0x0C, 4, 0) < 2000
    clock.skip_to(2.001e9)
    w.update()
    assert w.reset_request == "watchdog"
    w.after_reset(True)
    assert w.read(0x00, 4, 0) == 4  # WDTOF says who reset the part
    w.write(0x00, 4, 3, 0)
    w.write(0x08, 4, 0xAA, 0)
    w.write(0x08, 4, 0x55, 0)
    w.write(0x08, 4, 0xAA, 0)
    w.read(0x0C, 4, 0)  # another watchdog register between 0xAA and 0x55
    assert w.reset_request == "watchdog feed error"
