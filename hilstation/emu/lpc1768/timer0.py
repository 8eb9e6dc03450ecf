"""TIMER0 (UM10360 chapter 21): the prescaler and counter at PCLK_TIMER0, match register 0 with its interrupt,
reset and stop (MCR bits 0-2), the interrupt flags. The counter is computed from emulated time, not ticked."""

from __future__ import annotations

from hilstation.emu.clock import Clock
from hilstation.emu.lpc1768.syscon import SystemControl
from hilstation.emu.mmio import EmulatorError, Peripheral

IRQ = 1  # TIMER0 (UM10360 chapter 6)
MASK32 = 0xFFFFFFFF
TCR_ENABLE, TCR_RESET = 1, 2
MCR_MR0I, MCR_MR0R, MCR_MR0S = 1, 2, 4


class Timer0(Peripheral):
    name = "TIMER0"

    def __init__(self, clock: Clock, syscon: SystemControl) -> None:
        super().__init__(0x40004000, 0x4000)
        self.clock, self.syscon = clock, syscon
        self.ir = self.tcr = self.pr = self.mcr = self.mr0 = 0
        self._tc = self._pc = 0  # at _at_ns
        self._at_ns = 0.0
        syscon.listeners.append(self._rebase)
        ref = "UM10360 21.6"
        self.add("T0IR", 0x00, f"{ref}.1", self._read_ir, self._write_ir)
        self.add("T0TCR", 0x04, f"{ref}.2", lambda: self.tcr, self._write_tcr)
        self.add("T0TC", 0x08, f"{ref}.3", lambda: self._now()[0], self._write_tc)
        self.add("T0PR", 0x0C, f"{ref}.4", lambda: self.pr, self._write_pr)
        self.add("T0PC", 0x10, f"{ref}.5", lambda: self._now()[1], self._write_pc)
        self.add("T0MCR", 0x14, f"{ref}.7", lambda: self.mcr, self._write_mcr)
        self.add("T0MR0", 0x18, f"{ref}.8", lambda: self.mr0, self._write_mr0)

    def _counting(self) -> bool:
        return self.tcr == TCR_ENABLE and self.syscon.powered("TIMER0")

    def _ticks_since(self, t_ns: float) -> int:
        """PCLK cycles from _at_ns to t_ns."""
        return int((t_ns - self._at_ns) * self.syscon.pclk_hz("TIMER0") / 1e9) if self._counting() else 0

    def _now(self) -> tuple[int, int]:
        """(TC, PC) now, the match's reset and stop applied (_update moves the base past a match)."""
        self._update()
        total = self._pc + self._ticks_since(self.clock.now_ns)
        return (self._tc + total // (self.pr + 1)) & MASK32, total % (self.pr + 1)

    def _rebase(self) -> None:
        self._tc, self._pc = self._now()
        self._at_ns = self.clock.now_ns

    def next_match_ns(self) -> float | None:
        """When TC next becomes MR0 (the match), or None if it cannot."""
        if not self._counting() or not self.mcr:
            return None
        to_go = ((self.mr0 - self._tc) & MASK32) or (1 << 32)
        ticks = to_go * (self.pr + 1) - self._pc
        return self._at_ns + ticks * 1e9 / self.syscon.pclk_hz("TIMER0")

    def _update(self) -> None:
        """Applies every match up to now: the flag, then reset or stop (UM10360 21.6.7)."""
        # without reset or stop the counter runs on past MR0, and the next match is a full wrap away
        while (at := self.next_match_ns()) is not None and at <= self.clock.now_ns:
            self._tc, self._pc, self._at_ns = self.mr0, 0, at
            if self.mcr & MCR_MR0I:
                self.ir |= 1
            if self.mcr & MCR_MR0R:
                self._tc = 0
            if self.mcr & MCR_MR0S:
                self.tcr &= ~TCR_ENABLE

    def irq_line(self) -> bool:
        self._update()
        return bool(self.ir & 1)

    def _read_ir(self) -> int:
        self._update()
        return self.ir

    def _write_ir(self, value: int) -> None:
        self._update()
        self.ir &= ~value & 0x3F  # writing 1 clears the flag

    def _write_tcr(self, value: int) -> None:
        self._rebase()
        if value & ~3:
            raise EmulatorError(f"T0TCR 0x{value:X}: only enable and reset exist")
        if value & TCR_RESET:
            self._tc = self._pc = 0
        self.tcr = value & 3

    def _write_tc(self, value: int) -> None:
        self._rebase()
        self._tc = value & MASK32

    def _write_pr(self, value: int) -> None:
        self._rebase()
        self.pr = value & MASK32

    def _write_pc(self, value: int) -> None:
        self._rebase()
        self._pc = value & MASK32

    def _write_mcr(self, value: int) -> None:
        if value & ~7:
            raise EmulatorError(f"T0MCR 0x{value:X}: only MR0's interrupt, reset and stop are modelled")
        self._rebase()
        self.mcr = value

    def _write_mr0(self, value: int) -> None:
        self._rebase()
        self.mr0 = value & MASK32
