"""The watchdog (UM10360 chapter 28): WDMOD, WDTC, the feed sequence, WDTV, WDCLKSEL on the internal RC
oscillator. Its count runs at WDCLK / 4 (1 MHz from the 4 MHz IRC) once the first valid feed starts it; at
zero it resets the part (WDRESET) with WDTOF set, or only sets WDINT. A wrong feed sequence while it runs
resets the part at once (28.4.3)."""

from __future__ import annotations

from hilstation.emu.clock import Clock
from hilstation.emu.mmio import EmulatorError, Peripheral

WDEN, WDRESET, WDTOF, WDINT = 1, 2, 4, 8
WDCLK_HZ = 4_000_000.0 / 4  # the IRC through the watchdog's fixed divide by 4
WDTC_MIN = 0xFF  # a smaller WDTC is taken as 0xFF (28.4.2)


class Watchdog(Peripheral):
    name = "WDT"

    def __init__(self, clock: Clock) -> None:
        super().__init__(0x40000000, 0x4000)
        self.clock = clock
        self.wdmod = 0
        self.wdtc = WDTC_MIN
        self.wdclksel = 0
        self.running = False
        self._reload_ns = 0.0
        self._fed_aa = False
        self.reset_request: str | None = None
        ref = "UM10360 28.4"
        self.add("WDMOD", 0x00, f"{ref}.1", lambda: self.wdmod, self._write_wdmod)
        self.add("WDTC", 0x04, f"{ref}.2", lambda: self.wdtc, self._write_wdtc)
        self.add("WDFEED", 0x08, f"{ref}.3", None, self._feed)
        self.add("WDTV", 0x0C, f"{ref}.4", self._wdtv)
        self.add("WDCLKSEL", 0x10, f"{ref}.5", lambda: self.wdclksel, self._write_clksel)

    def after_reset(self, by_watchdog: bool) -> None:
        """The part's reset: the watchdog stops, WDMOD clears but for WDTOF, which says it was the watchdog."""
        self.wdmod = WDTOF if by_watchdog else self.wdmod & WDTOF
        self.wdtc = WDTC_MIN
        self.running = False
        self._fed_aa = False
        self.reset_request = None

    def expires_ns(self) -> float | None:
        return self._reload_ns + self.wdtc * 1e9 / WDCLK_HZ if self.running else None

    def update(self) -> None:
        at = self.expires_ns()
        if at is None or self.clock.now_ns < at:
            return
        if self.wdmod & WDRESET:
            self.reset_request = "watchdog"
            self.running = False
        else:
            self.wdmod |= WDINT
            self._reload_ns = self.clock.now_ns

    def _wdtv(self) -> int:
        self._broken_feed()
        at = self.expires_ns()
        if at is None:
            return self.wdtc
        return max(0, int((at - self.clock.now_ns) * WDCLK_HZ / 1e9))

    def _broken_feed(self) -> None:
        # 28.4.3: after 0xAA, an access to another watchdog register before the 0x55 is a feed error
        if self._fed_aa:
            self._fed_aa = False
            if self.wdmod & WDEN and self.running:
                self.reset_request = "watchdog feed error"

    def _write_wdmod(self, value: int) -> None:
        self._broken_feed()
        if value & ~(WDEN | WDRESET | WDTOF | WDINT):
            raise EmulatorError(f"WDMOD 0x{value:X}: reserved bits set")
        # WDEN and WDRESET are set by software only, cleared by a reset; WDTOF by software (28.4.1)
        keep = self.wdmod & (WDEN | WDRESET | WDINT)
        self.wdmod = keep | (value & (WDEN | WDRESET)) | (value & self.wdmod & WDTOF)

    def _write_wdtc(self, value: int) -> None:
        self._broken_feed()
        self.wdtc = max(WDTC_MIN, value & 0xFFFFFFFF)

    def _write_clksel(self, value: int) -> None:
        self._broken_feed()
        if value & 3 != 0:
            raise EmulatorError(f"WDCLKSEL {value & 3}: only the internal RC oscillator (0) is modelled")
        self.wdclksel = value & 3

    def _feed(self, value: int) -> None:
        if value == 0xAA and not self._fed_aa:
            self._fed_aa = True
            return
        if value == 0x55 and self._fed_aa:
            self._fed_aa = False
            if self.wdmod & WDEN:
                self.running = True
                self._reload_ns = self.clock.now_ns
            return
        self._fed_aa = True
        self._broken_feed()
