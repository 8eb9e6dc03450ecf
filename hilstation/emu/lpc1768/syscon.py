"""LPC1768 system control: oscillators, PLL0, the CPU and peripheral clock dividers, power control, the flash
accelerator's wait states (UM10360 chapters 3, 4 and 5). Section numbers are those of UM10360 Rev. 4.1.

What a HAL can get wrong here stops the run with what and where (EmulatorError), as it would leave a real
board dead or running out of specification: a PLL0 change without the feed sequence takes no effect (as on
the part), a connect before lock, a clock source changed while PLL0 is connected, a CPU clock above 100 MHz
or above what FLASHCFG's wait states allow, a divider the manual forbids while PLL0 is connected.
"""

from __future__ import annotations

from collections.abc import Callable

from hilstation.emu.clock import Clock
from hilstation.emu.mmio import EmulatorError, Peripheral

IRC_HZ = 4_000_000.0
CRYSTAL_HZ = 12_000_000.0  # the mbed LPC1768's main oscillator
OSC_START_NS = 1_000_000.0  # assumed crystal start-up: the manual gives none; the HAL's wait is 0.5 s
PLL_LOCK_NS = 100_000.0  # assumed lock time: the manual gives none
FCCO_MIN_HZ, FCCO_MAX_HZ = 275e6, 550e6  # UM10360 4.5.10
CCLK_MAX_HZ = 100e6  # the LPC1768 (LPC1769: 120 MHz)
# FLASHTIM: the CPU clock each setting allows (UM10360 5.4.1: FLASHTIM 0 = 1 clock up to 20 MHz ... 4 = 5
# clocks up to 100 MHz, 5 = 6 clocks, safe at any)
FLASHTIM_MAX_HZ = {0: 20e6, 1: 40e6, 2: 60e6, 3: 80e6, 4: 100e6, 5: 120e6}
PCONP_RESET = 0x042887DE  # UM10360 4.8.9: the per-bit reset values
PCLK_DIV = {0: 4, 1: 1, 2: 2, 3: 8}  # PCLKSELn field: CCLK / 4, / 1, / 2, / 8 (UM10360 4.7.3)
PCLK_FIELD = {"TIMER0": (0, 2), "UART0": (0, 6), "I2C1": (1, 6)}  # (PCLKSEL0 or 1, bit)
PCONP_BIT = {"TIMER0": 1, "UART0": 3, "I2C1": 19}

SCS_OSCEN = 1 << 5
SCS_OSCSTAT = 1 << 6
SCS_OSCRANGE = 1 << 4
PLLE, PLLC = 1, 2


class SystemControl(Peripheral):
    """The SYSCON block at 0x400FC000."""

    name = "SYSCON"

    def __init__(self, clock: Clock, *, crystal: bool = True) -> None:
        super().__init__(0x400FC000, 0x4000)
        self.clock = clock
        self.crystal = crystal  # False: the crystal never starts (a board fault: the HAL falls back to the IRC)
        self.listeners: list[Callable[[], None]] = []  # told just before a clock changes
        self.flashcfg = 0x303A
        self.pll0con = self.pll0cfg = 0  # written, awaiting a feed
        self.active_con = self.active_cfg = 0  # in force since the last feed
        self.enabled_at_ns: float | None = None
        self.feed_state = 0
        self.cclkcfg = 0
        self.clksrcsel = 0
        self.scs = 0
        self.osc_started_ns: float | None = None
        self.pclksel = [0, 0]
        self.pconp = PCONP_RESET
        ref = "UM10360"
        self.add("FLASHCFG", 0x000, f"{ref} 5.4.1", lambda: self.flashcfg, self._flashcfg)
        self.add("PLL0CON", 0x080, f"{ref} 4.5.3", lambda: self.pll0con, self._pll0con)
        self.add("PLL0CFG", 0x084, f"{ref} 4.5.4", lambda: self.pll0cfg, self._pll0cfg)
        self.add("PLL0STAT", 0x088, f"{ref} 4.5.5", self._pll0stat)
        self.add("PLL0FEED", 0x08C, f"{ref} 4.5.8", None, self._feed)
        self.add("PCONP", 0x0C4, f"{ref} 4.8.9", lambda: self.pconp, self._pconp)
        self.add("CCLKCFG", 0x104, f"{ref} 4.7.1", lambda: self.cclkcfg, self._cclkcfg)
        self.add("CLKSRCSEL", 0x10C, f"{ref} 4.4.1", lambda: self.clksrcsel, self._clksrcsel)
        self.add("SCS", 0x1A0, f"{ref} 3.7.1", self._scs_read, self._scs_write)
        self.add("PCLKSEL0", 0x1A8, f"{ref} 4.7.3", lambda: self.pclksel[0], lambda v: self._pclksel(0, v))
        self.add("PCLKSEL1", 0x1AC, f"{ref} 4.7.3", lambda: self.pclksel[1], lambda v: self._pclksel(1, v))

    # -- clocks seen by the rest of the board --------------------------------------------------------------

    def source_hz(self) -> float:
        return CRYSTAL_HZ if self.clksrcsel == 1 else IRC_HZ

    def locked(self) -> bool:
        if not self.active_con & PLLE or self.enabled_at_ns is None:
            return False
        fcco = self._fcco_hz()
        return FCCO_MIN_HZ <= fcco <= FCCO_MAX_HZ and self.clock.now_ns >= self.enabled_at_ns + PLL_LOCK_NS

    def connected(self) -> bool:
        return self.active_con == PLLE | PLLC

    def cclk_hz(self) -> float:
        pllclk = self._fcco_hz() if self.connected() else self.source_hz()
        return pllclk / (self.cclkcfg + 1)

    def pclk_hz(self, peripheral: str) -> float:
        reg, bit = PCLK_FIELD[peripheral]
        return self.cclk_hz() / PCLK_DIV[(self.pclksel[reg] >> bit) & 3]

    def powered(self, peripheral: str) -> bool:
        return bool(self.pconp >> PCONP_BIT[peripheral] & 1)

    def _fcco_hz(self) -> float:
        m = (self.active_cfg & 0x7FFF) + 1
        n = ((self.active_cfg >> 16) & 0xFF) + 1
        return 2 * m * self.source_hz() / n

    def _clock_change(self, change: Callable[[], None]) -> None:
        for listener in self.listeners:
            listener()
        change()
        hz = self.cclk_hz()
        if hz > CCLK_MAX_HZ:
            raise EmulatorError(f"CPU clock {hz / 1e6:.0f} MHz, above the LPC1768's 100 MHz")
        flashtim = (self.flashcfg >> 12) & 0xF
        if hz > FLASHTIM_MAX_HZ.get(flashtim, 0.0):
            raise EmulatorError(
                f"CPU clock {hz / 1e6:.0f} MHz with FLASHCFG's FLASHTIM {flashtim} ({flashtim + 1} clocks): "
                "the flash cannot keep up (UM10360 5.4.1)"
            )
        self.clock.set_cclk(hz)

    # -- registers ---------------------------------------------------------------------------------------

    def _flashcfg(self, value: int) -> None:
        if value & 0xFFF != 0x03A:
            raise EmulatorError(f"FLASHCFG 0x{value:04X}: bits 11:0 must keep their reset value 0x03A")
        self.flashcfg = value & 0xFFFF

    def _pll0con(self, value: int) -> None:
        self.pll0con = value & 3
        self.feed_state = 0

    def _pll0cfg(self, value: int) -> None:
        self.pll0cfg = value & 0xFF7FFF
        self.feed_state = 0

    def _pll0stat(self) -> int:
        locking = self.active_con & PLLE and not self.locked() and FCCO_MIN_HZ <= self._fcco_hz() <= FCCO_MAX_HZ
        if locking and self.enabled_at_ns is not None:
            self.clock.skip_to(self.enabled_at_ns + PLL_LOCK_NS)  # the HAL polls for lock: skip the wait
        lock = 1 << 26 if self.locked() else 0
        return self.active_cfg | ((self.active_con & 1) << 24) | ((self.active_con >> 1 & 1) << 25) | lock

    def _feed(self, value: int) -> None:
        # UM10360 4.5.8: 0xAA then 0x55, two writes in a row, make PLL0CON and PLL0CFG take effect
        if value == 0xAA:
            self.feed_state = 1
            return
        if value != 0x55 or self.feed_state != 1:
            self.feed_state = 0
            return
        self.feed_state = 0
        self._apply_feed()

    def _apply_feed(self) -> None:
        con, cfg = self.pll0con, self.pll0cfg
        if con & PLLC and not con & PLLE:
            con = 0  # connect without enable is not a valid state (UM10360 4.5.3): PLL0 is off
        if con & PLLC and not (self.active_con & PLLE and self.locked() and cfg == self.active_cfg):
            raise EmulatorError("PLL0 connected before it was enabled and locked (UM10360 4.5.13)")
        if con & PLLC and self.cclkcfg < 2:
            raise EmulatorError(f"PLL0 connected with CCLKCFG {self.cclkcfg}: 0 and 1 are not allowed (4.7.1)")
        if (con & PLLE and not self.active_con & PLLE) or cfg != self.active_cfg:
            self.enabled_at_ns = self.clock.now_ns  # (re)starts the lock
        if not con & PLLE:
            self.enabled_at_ns = None

        def change() -> None:
            self.active_con, self.active_cfg = con, cfg

        self._clock_change(change)

    def _pconp(self, value: int) -> None:
        self.pconp = value & 0xEFEFF7DE  # the reserved bits read 0

    def _cclkcfg(self, value: int) -> None:
        if self.connected() and (value & 0xFF) < 2:
            raise EmulatorError(f"CCLKCFG {value} while PLL0 is connected: 0 and 1 are not allowed (4.7.1)")
        self._clock_change(lambda: setattr(self, "cclkcfg", value & 0xFF))

    def _clksrcsel(self, value: int) -> None:
        if self.connected():
            raise EmulatorError("CLKSRCSEL changed while PLL0 is connected (UM10360 4.4.1)")
        if value & 3 == 1 and not self._scs_read() & SCS_OSCSTAT:
            raise EmulatorError("CLKSRCSEL selects the main oscillator before it is running (SCS.OSCSTAT, 3.7.1)")
        if value & 3 == 2:
            raise EmulatorError("CLKSRCSEL selects the RTC oscillator: not modelled")
        self._clock_change(lambda: setattr(self, "clksrcsel", value & 3))

    def _scs_read(self) -> int:
        running = False
        if self.scs & SCS_OSCEN and self.crystal and self.osc_started_ns is not None:
            start = self.osc_started_ns + OSC_START_NS
            self.clock.skip_to(start)  # the HAL polls OSCSTAT: skip to the crystal's start
            running = True
        return self.scs | (SCS_OSCSTAT if running else 0)

    def _scs_write(self, value: int) -> None:
        if value & ~(SCS_OSCEN | SCS_OSCRANGE):
            raise EmulatorError(f"SCS write 0x{value:X}: only OSCRANGE and OSCEN are modelled")
        if value & SCS_OSCRANGE:
            raise EmulatorError("SCS.OSCRANGE set: the mbed's 12 MHz crystal is in the 1-20 MHz range (3.7.1)")
        if value & SCS_OSCEN and not self.scs & SCS_OSCEN:
            self.osc_started_ns = self.clock.now_ns
        self.scs = value

    def _pclksel(self, reg: int, value: int) -> None:
        if self.connected():
            raise EmulatorError(f"PCLKSEL{reg} written with PLL0 connected (LPC176x errata PCLKSELx.1)")
        self._clock_change(lambda: self.pclksel.__setitem__(reg, value))
