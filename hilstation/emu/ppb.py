"""The Cortex-M3's own registers that the image uses, in the private peripheral bus (ARMv7-M ARM B3): NVIC
enables (B3.4), the system reset request in AIRCR (B3.2.6), DEMCR's trace enable (C1.6.5) and the DWT cycle
counter (C1.8.8)."""

from __future__ import annotations

from collections.abc import Callable

from hilstation.emu.cortex_m3 import CortexM3
from hilstation.emu.mmio import EmulatorError, Peripheral

IRQS = 35  # the LPC1768's interrupts, 0 (WDT) to 34 (CAN activity): UM10360 chapter 6, NVIC
AIRCR_VECTKEY = 0x05FA
AIRCR_SYSRESETREQ = 1 << 2
DEMCR_TRCENA = 1 << 24


class SystemControlSpace(Peripheral):
    """NVIC ISER0/1, ICER0/1, ISPR0/1, ICPR0/1 and the SCB's AIRCR (0xE000E000-0xE000EFFF)."""

    name = "SCS"

    def __init__(self, core: CortexM3) -> None:
        super().__init__(0xE000E000, 0x1000)
        self.core = core
        self.demcr = 0
        # (name, offset, section, the set it shows, whether a 1 written sets or clears)
        nvic = (
            ("ISER", 0x100, "B3.4.4", core.enabled, self._set),
            ("ICER", 0x180, "B3.4.5", core.enabled, self._clear),
            ("ISPR", 0x200, "B3.4.6", core.pending, self._set),
            ("ICPR", 0x280, "B3.4.7", core.pending, self._clear),
        )
        for name, offset, section, irqs, change in nvic:
            for word in (0, 1):
                ref = f"ARMv7-M ARM {section}"
                self.add(f"NVIC_{name}{word}", offset + 4 * word, ref, self._bits(irqs, word), change(irqs, word))
        self.add("SCB_AIRCR", 0xD0C, "ARMv7-M ARM B3.2.6", lambda: 0xFA050000, self._aircr)
        self.add("DEMCR", 0xDFC, "ARMv7-M ARM C1.6.5", lambda: self.demcr, self._demcr)

    @staticmethod
    def _bits(irqs: set[int], word: int) -> Callable[[], int]:
        return lambda: sum(1 << (i - 32 * word) for i in irqs if 32 * word <= i < 32 * word + 32)

    def _set(self, irqs: set[int], word: int) -> Callable[[int], None]:
        def write(value: int) -> None:
            irqs.update(32 * word + b for b in range(32) if value >> b & 1 and 32 * word + b < IRQS)
            self.core.stop_soon()  # an enable or a pend may make an interrupt deliverable

        return write

    def _clear(self, irqs: set[int], word: int) -> Callable[[int], None]:
        return lambda value: irqs.difference_update(32 * word + b for b in range(32) if value >> b & 1)

    def _aircr(self, value: int) -> None:
        if value >> 16 != AIRCR_VECTKEY:
            return  # without the key the write is ignored (B3.2.6)
        if value & AIRCR_SYSRESETREQ:
            self.core.reset_request = "software"
            self.core.stop_soon()
        elif value & 0xFFFF:
            raise EmulatorError(f"SCB_AIRCR write 0x{value:08X}: only SYSRESETREQ is modelled")

    def _demcr(self, value: int) -> None:
        if value & ~DEMCR_TRCENA:
            raise EmulatorError(f"DEMCR write 0x{value:08X}: only TRCENA is modelled")
        self.demcr = value


class DataWatchpoint(Peripheral):
    """DWT_CTRL (CYCCNTENA only) and DWT_CYCCNT, which counts the core's cycles while enabled."""

    name = "DWT"

    def __init__(self, core: CortexM3, scs: SystemControlSpace) -> None:
        super().__init__(0xE0001000, 0x1000)
        self.core, self.scs = core, scs
        self.ctrl = 0x40000000  # NUMCOMP = 4 in bits 31:28 (the M3's DWT); CYCCNTENA off
        self._base = 0
        self._at = 0
        self.add("DWT_CTRL", 0x000, "ARMv7-M ARM C1.8.7", lambda: self.ctrl, self._write_ctrl)
        self.add("DWT_CYCCNT", 0x004, "ARMv7-M ARM C1.8.8", self._read_cyccnt, self._write_cyccnt)

    def _counting(self) -> bool:
        return bool(self.ctrl & 1) and bool(self.scs.demcr & DEMCR_TRCENA)

    def _read_cyccnt(self) -> int:
        if not self._counting():
            return self._base
        return (self._base + self.core.clock.cycles - self._at) & 0xFFFFFFFF

    def _write_cyccnt(self, value: int) -> None:
        self._base, self._at = value & 0xFFFFFFFF, self.core.clock.cycles

    def _write_ctrl(self, value: int) -> None:
        if (value ^ self.ctrl) & ~1 & 0x0FFFFFFF:
            raise EmulatorError(f"DWT_CTRL write 0x{value:08X}: only CYCCNTENA is modelled")
        self._base, self._at = self._read_cyccnt(), self.core.clock.cycles
        self.ctrl = (self.ctrl & ~1) | (value & 1)
