"""I2C1 as a master (UM10360 chapter 19): I2CONSET/I2CONCLR (I2EN, STA, STO, SI, AA), I2STAT, I2DAT,
I2ADR0, I2SCLH/I2SCLL, and the master-transmitter and master-receiver states (19.10.1-19.10.2; status codes
0x08 START, 0x10 repeated START, 0x18/0x20 SLA+W ACK/NACK, 0x28/0x30 data sent ACK/NACK, 0x38 arbitration
lost, 0x40/0x48 SLA+R ACK/NACK, 0x50/0x58 data received ACK/NACK, 0xF8 nothing to report).

Each step starts when the software clears SI (or sets STA on an idle bus) and ends, SI set with the new
state, after its time on the wire at the rate SCLH and SCLL give (a START one bit, a byte and its
acknowledge nine). A poll of CONSET or STAT while a step is in flight skips to its end (the CPU would spin
there). The bytes become the sensor models' transfers (sensors.py): a register address and data, a STOP (a
write); a register address, a repeated START and reads (a read). A sensor holding SDA low leaves the bus
busy: a START never happens, and the HAL's timeout and bus recovery must free it (pins.py).
"""

from __future__ import annotations

from collections.abc import Callable

from hilstation.emu.clock import Clock
from hilstation.emu.lpc1768.pins import Gpio0, PinConnect
from hilstation.emu.lpc1768.sensors import SensorBus
from hilstation.emu.lpc1768.syscon import SystemControl
from hilstation.emu.mmio import EmulatorError, Peripheral

AA, SI, STO, STA, I2EN = 0x04, 0x08, 0x10, 0x20, 0x40
START, RESTART, SLAW_ACK, SLAW_NACK, DATA_ACK, DATA_NACK = 0x08, 0x10, 0x18, 0x20, 0x28, 0x30
SLAR_ACK, SLAR_NACK, RX_ACK, RX_NACK, IDLE = 0x40, 0x48, 0x50, 0x58, 0xF8
READ_AHEAD = 64  # bytes fetched from a model at SLA+R: more than any burst the drivers read


class I2c1(Peripheral):
    name = "I2C1"

    def __init__(self, clock: Clock, syscon: SystemControl, pins: PinConnect, gpio: Gpio0, bus: SensorBus) -> None:
        super().__init__(0x4005C000, 0x4000)
        self.clock, self.syscon, self.pins, self.gpio, self.bus = clock, syscon, pins, gpio, bus
        self.con = 0
        self.stat = IDLE
        self.dat = 0
        self.adr0 = 0
        self.sclh = self.scll = 4
        self._step: tuple[float, Callable[[], int]] | None = None  # (ends at, gives the next state)
        self._addr: int | None = None  # the slave of the transfer in progress
        self._written: list[int] = []  # bytes after SLA+W: the register address, then data
        self._read: bytes = b""
        self._read_at = 0
        self.transfers = 0
        ref = "UM10360 19.8"
        self.add("I2C1CONSET", 0x00, f"{ref}.1", self._read_conset, self._write_conset)
        self.add("I2C1STAT", 0x04, f"{ref}.2", self._read_stat)
        self.add("I2C1DAT", 0x08, f"{ref}.3", lambda: self.dat, self._write_dat)
        self.add("I2C1ADR0", 0x0C, f"{ref}.5", lambda: self.adr0, lambda v: setattr(self, "adr0", v & 0xFF))
        self.add("I2C1SCLH", 0x10, f"{ref}.6", lambda: self.sclh, self._write_sclh)
        self.add("I2C1SCLL", 0x14, f"{ref}.6", lambda: self.scll, self._write_scll)
        self.add("I2C1CONCLR", 0x18, f"{ref}.4", None, self._write_conclr)

    # -- timing --------------------------------------------------------------------------------------------

    def bit_ns(self) -> float:
        return (self.sclh + self.scll) * 1e9 / self.syscon.pclk_hz("I2C1")

    def _begin(self, bits: int, then: Callable[[], int]) -> None:
        self._step = (self.clock.now_ns + bits * self.bit_ns(), then)

    def _settle(self, *, wait: bool) -> None:
        """Ends the step in flight if its time has come (or, polled, skips the clock to it)."""
        if self._step is None:
            return
        end, then = self._step
        if wait:
            self.clock.skip_to(end)
        if self.clock.now_ns >= end:
            self._step = None
            self.stat = then()
            self.con |= SI

    def next_event_ns(self) -> float | None:
        return self._step[0] if self._step else None

    def update(self) -> None:
        self._settle(wait=False)

    def irq_line(self) -> bool:
        return False  # the HAL polls: its interrupt is never enabled, and NVIC enables are checked there

    # -- the wire ----------------------------------------------------------------------------------------------

    def _bus_free(self) -> bool:
        return self.gpio.sda_high() and self.gpio.scl_high() and self.pins.i2c1_pins()

    def _try_start(self) -> None:
        if self._step is None and self._bus_free():
            self._begin(1, lambda: RESTART if self._addr is not None else START)

    def _after_address(self) -> int:
        addr, read = self.dat >> 1, self.dat & 1
        self.transfers += 1
        if not self.bus.answers(addr):
            self._addr = None
            return SLAR_NACK if read else SLAW_NACK
        if read:
            if self._addr != addr or len(self._written) != 1:
                raise EmulatorError(
                    f"I2C1 read of 0x{addr:02X} without a register address written just before: not modelled"
                )
            self._read, self._read_at = self.bus.read(addr, self._written[0], READ_AHEAD), 0
            self._written = []
            return SLAR_ACK
        self._flush()
        self._addr, self._written = addr, []
        return SLAW_ACK

    def _after_data(self) -> int:
        if self._addr is None:
            raise EmulatorError("I2C1 data byte with no slave addressed")
        if self._written and self.bus.nacks_data(self._addr):
            return DATA_NACK
        self._written.append(self.dat)
        return DATA_ACK

    def _after_receive(self, ack: bool) -> int:
        if self._read_at >= len(self._read):
            raise EmulatorError(f"I2C1 burst read of more than {READ_AHEAD} bytes: not modelled")
        self.dat = self._read[self._read_at]
        self._read_at += 1
        return RX_ACK if ack else RX_NACK

    def _flush(self) -> None:
        """A write transfer ends (STOP or a new address): the model takes it."""
        if self._addr is not None and self._written:
            self.bus.write(self._addr, bytes(self._written))
        self._written = []

    def _stop(self) -> None:
        self._flush()
        self._addr = None
        self._read = b""
        self.con &= ~STO
        self.stat = IDLE

    def _next_step(self) -> None:
        """SI was cleared: what the controller does now, from its state and the flags (19.10)."""
        if self.con & STO:
            self._stop()
            if self.con & STA:
                self._try_start()
            return
        if self.con & STA:
            if self._bus_free():
                self._begin(1, lambda: RESTART if self._addr is not None or self._written else START)
            return
        state = self.stat
        if state in (START, RESTART):
            self._begin(9, self._after_address)
        elif state in (SLAW_ACK, DATA_ACK):
            self._begin(9, self._after_data)
        elif state in (SLAR_ACK, RX_ACK):
            ack = bool(self.con & AA)
            self._begin(9, lambda: self._after_receive(ack))
        elif state != IDLE:
            raise EmulatorError(f"I2C1 SI cleared in state 0x{state:02X} without STA or STO: the bus would hang")

    # -- registers ---------------------------------------------------------------------------------------------

    def _read_conset(self) -> int:
        self._settle(wait=True)
        return self.con

    def _read_stat(self) -> int:
        self._settle(wait=True)
        return self.stat

    def _write_conset(self, value: int) -> None:
        if not self.syscon.powered("I2C1"):
            raise EmulatorError("I2C1 used with its power off (PCONP bit 19, UM10360 4.8.9)")
        if value & ~(AA | SI | STO | STA | I2EN):
            raise EmulatorError(f"I2C1CONSET 0x{value:X}: reserved bits")
        self._settle(wait=False)
        self.con |= value & (AA | STO | STA | I2EN)
        if value & STA and not self.con & SI and self._addr is None and not self._written:
            self._try_start()  # STA on an idle bus: a START now (19.10.1)
        if value & STO and not self.con & SI and self._addr is None:
            self.con &= ~STO  # a STOP with nothing to stop

    def _write_conclr(self, value: int) -> None:
        self._settle(wait=False)
        was_si = bool(self.con & SI)
        self.con &= ~(value & (AA | SI | STA | I2EN))  # STO is cleared by the hardware only
        if value & I2EN:
            self._reset_bus_state()
        if value & SI and was_si and self.con & I2EN:
            self._next_step()

    def _reset_bus_state(self) -> None:
        self._step, self._addr, self._written, self._read = None, None, [], b""
        self.stat = IDLE

    def _write_dat(self, value: int) -> None:
        if self._step is not None:
            raise EmulatorError("I2C1DAT written while a byte is on the wire (SI clear): it would be lost (19.8.3)")
        self.dat = value & 0xFF

    def _write_sclh(self, value: int) -> None:
        self._check_scl(value)
        self.sclh = value & 0xFFFF

    def _write_scll(self, value: int) -> None:
        self._check_scl(value)
        self.scll = value & 0xFFFF

    @staticmethod
    def _check_scl(value: int) -> None:
        if value & 0xFFFF < 4:
            raise EmulatorError(f"I2C1 SCLH/SCLL {value}: below the minimum of 4 (19.8.6)")
