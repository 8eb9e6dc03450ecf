"""The pin connect block's PINSEL0 and PINMODE_OD0 (UM10360 chapter 8) and port 0 of the fast GPIO (chapter
9), as far as they decide the I2C1 wires: P0.0 (SDA1) and P0.1 (SCL1), function 3 for I2C1, open drain.

A wire is low when anything drives it low: the GPIO as an output at 0, or a sensor holding SDA (the stuck-bus
fault). A sensor stuck in the middle of a byte lets go of SDA after the clocks it still needed: the HAL's
bus recovery clocks SCL by GPIO until it does (lpc1768_i2c.c).
"""

from __future__ import annotations

from hilstation.emu.mmio import Peripheral

SDA, SCL = 1 << 0, 1 << 1


class PinConnect(Peripheral):
    name = "PINCONNECT"

    def __init__(self) -> None:
        super().__init__(0x4002C000, 0x4000)
        self.pinsel0 = 0
        self.pinmode_od0 = 0
        self.add("PINSEL0", 0x00, "UM10360 8.5.1", lambda: self.pinsel0, self._pinsel0)
        self.add("PINMODE_OD0", 0x68, "UM10360 8.5.4", lambda: self.pinmode_od0, self._od0)

    def _pinsel0(self, value: int) -> None:
        self.pinsel0 = value & 0xFFFFFFFF

    def _od0(self, value: int) -> None:
        self.pinmode_od0 = value & 0x7FFF8FFF

    def i2c1_pins(self) -> bool:
        """P0.0 and P0.1 are SDA1 and SCL1 (function 3), open drain as a bus needs."""
        return self.pinsel0 & 0xF == 0xF

    def open_drain(self) -> bool:
        return self.pinmode_od0 & (SDA | SCL) == SDA | SCL


class Gpio0(Peripheral):
    """FIO0DIR, FIO0MASK, FIO0PIN, FIO0SET, FIO0CLR (UM10360 9.5); the other ports are not modelled."""

    name = "GPIO"

    def __init__(self, pins: PinConnect) -> None:
        super().__init__(0x2009C000, 0x4000)
        self.pins = pins
        self.dir = self.mask = self.latch = 0
        self.stuck_clocks = 0  # > 0: a sensor holds SDA low until SCL has risen this many times more
        self._scl_was_high = True
        ref = "UM10360 9.5"
        self.add("FIO0DIR", 0x00, f"{ref}.1", lambda: self.dir, self._write_dir, widths=(1, 2, 4))
        self.add("FIO0MASK", 0x10, f"{ref}.5", lambda: self.mask, self._write_mask, widths=(1, 2, 4))
        self.add("FIO0PIN", 0x14, f"{ref}.4", self._read_pin, self._write_pin, widths=(1, 2, 4))
        self.add("FIO0SET", 0x18, f"{ref}.2", lambda: self.latch, self._write_set, widths=(1, 2, 4))
        self.add("FIO0CLR", 0x1C, f"{ref}.3", None, self._write_clr, widths=(1, 2, 4))

    def gpio_low(self, bit: int) -> bool:
        """The GPIO drives this wire low (a GPIO pin, an output, latched 0)."""
        gpio = (self.pins.pinsel0 >> (2 * (bit.bit_length() - 1))) & 3 == 0
        return gpio and bool(self.dir & bit) and not self.latch & bit

    def sda_high(self) -> bool:
        return self.stuck_clocks == 0 and not self.gpio_low(SDA)

    def scl_high(self) -> bool:
        return not self.gpio_low(SCL)

    def _read_pin(self) -> int:
        wires = (SDA if self.sda_high() else 0) | (SCL if self.scl_high() else 0)
        return ((self.latch & ~(SDA | SCL)) | wires) & ~self.mask

    def _changed(self) -> None:
        scl = self.scl_high()
        if scl and not self._scl_was_high and self.stuck_clocks:
            self.stuck_clocks -= 1  # a clock: the stuck sensor shifts out one more bit
        self._scl_was_high = scl

    def _write_dir(self, value: int) -> None:
        self.dir = value & 0xFFFFFFFF
        self._changed()

    def _write_mask(self, value: int) -> None:
        self.mask = value & 0xFFFFFFFF

    def _write_pin(self, value: int) -> None:
        self.latch = (self.latch & self.mask) | (value & ~self.mask)
        self._changed()

    def _write_set(self, value: int) -> None:
        self.latch |= value & ~self.mask
        self._changed()

    def _write_clr(self, value: int) -> None:
        self.latch &= ~(value & ~self.mask)
        self._changed()
