"""The mbed LPC1768 as the image sees it: the Cortex-M3, its memories, the boot ROM's checksum check and IAP,
and the peripheral models, wired up; resets (software, watchdog) that keep RAM and flash, as the part does.

Memory map (UM10360 chapter 2): flash 512 KiB at 0, SRAM 32 KiB at 0x10000000, the boot ROM at 0x1FFF0000,
AHB SRAM 2 x 16 KiB at 0x2007C000, GPIO at 0x2009C000, APB peripherals from 0x40000000, the Cortex-M3's
private peripherals from 0xE0000000. Anything else stops the run (cortex_m3.py).
"""

from __future__ import annotations

import os
import statistics
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from unicorn import UC_PROT_EXEC, UC_PROT_READ

from hilstation.emu.clock import Clock
from hilstation.emu.cortex_m3 import CortexM3
from hilstation.emu.lpc1768.i2c1 import I2c1
from hilstation.emu.lpc1768.iap import AHB_SRAM, FLASH_BYTES, SRAM_BASE, SRAM_BYTES, Flash, IapRom
from hilstation.emu.lpc1768.image import check_image
from hilstation.emu.lpc1768.pins import Gpio0, PinConnect
from hilstation.emu.lpc1768.sensors import ADXL345_ADDR, ITG3200_ADDR, SensorBus, SensorFeed
from hilstation.emu.lpc1768.syscon import IRC_HZ, SystemControl
from hilstation.emu.lpc1768.timer0 import IRQ as TIMER0_IRQ
from hilstation.emu.lpc1768.timer0 import Timer0
from hilstation.emu.lpc1768.uart0 import IRQ as UART0_IRQ
from hilstation.emu.lpc1768.uart0 import Uart0
from hilstation.emu.lpc1768.wdt import Watchdog
from hilstation.emu.mmio import Peripheral
from hilstation.emu.ppb import DataWatchpoint, SystemControlSpace

PERIODS_KEPT = 6000  # the last minute at 100 Hz
DEFAULT_SERIAL = (0x4C504331, 0x37363845, 0x4D554C41, 0x544F5231)  # IAP 58's answer unless --uid says otherwise
SENSORS = {"gyro": ITG3200_ADDR, "accel": ADXL345_ADDR}


@dataclass(frozen=True)
class Faults:
    """Board faults, for the HAL's error paths: a part absent (its address NACKed), a part NACKing written data,
    SDA held low for some clocks from the start (the bus recovery must free it), no crystal."""

    absent: tuple[str, ...] = ()
    nack_writes: tuple[str, ...] = ()
    sda_stuck_clocks: int = 0
    no_crystal: bool = False
    hang_at_s: float | None = None  # the CPU stops executing once, at this emulated time: the watchdog's test
    power_cycles_at_s: tuple[float, ...] = ()  # power off and on: RAM lost, flash kept


@dataclass(frozen=True)
class Period:
    """One sample period of the firmware: instructions, cycles awake (instructions and busy waits on the I2C
    wire), bytes the UART sent (a SAMPLE frame and more when streaming)."""

    instructions: int
    busy_cycles: float
    tx_bytes: int


def period_figures(periods: list[Period]) -> dict[str, dict[str, float]]:
    """Median and largest instructions and busy cycles a period, with the stream on (a frame sent in the period)
    and off; what the firmware costs the CPU, beside the QEMU board's figures (docs/firmware.md)."""
    out: dict[str, dict[str, float]] = {}
    for name, chosen in (
        ("streaming", [p for p in periods if p.tx_bytes >= 20]),
        ("stream_off", [p for p in periods if p.tx_bytes == 0]),
    ):
        if chosen:
            out[name] = {
                "periods": len(chosen),
                "median_instructions": statistics.median(p.instructions for p in chosen),
                "max_instructions": max(p.instructions for p in chosen),
                "median_busy_cycles": statistics.median(p.busy_cycles for p in chosen),
            }
    return out


@dataclass
class Peripherals:
    """Every model, made new at each reset."""

    syscon: SystemControl
    timer0: Timer0
    uart0: Uart0
    wdt: Watchdog
    pins: PinConnect
    gpio: Gpio0
    i2c1: I2c1
    scs: SystemControlSpace
    dwt: DataWatchpoint

    def blocks(self) -> list[Peripheral]:
        return [self.syscon, self.timer0, self.uart0, self.wdt, self.pins, self.gpio, self.i2c1, self.scs, self.dwt]


def make_peripherals(
    clock: Clock,
    core: CortexM3,
    sensors: SensorBus,
    *,
    out: Callable[[bytes], None],
    link_baud: int,
    notice: Callable[[str], None],
    crystal: bool = True,
    watchdog_reset: bool = False,
) -> Peripherals:
    """Every model as at a reset, wired to each other, the core and the sensors."""
    syscon = SystemControl(clock, crystal=crystal)
    pins = PinConnect()
    gpio = Gpio0(pins)
    wdt = Watchdog(clock)
    wdt.after_reset(watchdog_reset)
    scs = SystemControlSpace(core)
    return Peripherals(
        syscon,
        Timer0(clock, syscon),
        Uart0(clock, syscon, out, link_baud, notice),
        wdt,
        pins,
        gpio,
        I2c1(clock, syscon, pins, gpio, sensors),
        scs,
        DataWatchpoint(core, scs),
    )


class Lpc1768:
    """The board: power on with `Lpc1768(...)`; the run loop (run.py) calls service() and next_event_ns() between
    the core's slices."""

    def __init__(
        self,
        image: bytes,
        *,
        out: Callable[[bytes], None],
        models: Path,
        feed: SensorFeed,
        flash_file: Path | None = None,
        serial: tuple[int, int, int, int] = DEFAULT_SERIAL,
        link_baud: int = 115200,
        faults: Faults = Faults(),
        notice: Callable[[str], None] = lambda line: None,
    ) -> None:
        check_image(image)
        self.link_baud, self.faults, self.notice = link_baud, faults, notice
        self._host_out = out
        self.tx_bytes = 0
        self.periods: deque[Period] = deque(maxlen=PERIODS_KEPT)
        self._mark: tuple[int, float, int] | None = None
        self.clock = Clock(IRC_HZ)
        self.core = CortexM3(self.clock)
        self.core.add_memory(0, FLASH_BYTES, prot=UC_PROT_READ | UC_PROT_EXEC)
        for base, size in ((SRAM_BASE, SRAM_BYTES), *AHB_SRAM):
            self.core.add_memory(base, size)
        self._power_on_ram()
        self.flash = Flash(self.core, flash_file)
        self.flash.load(image)
        self.iap = IapRom(self.core, self.clock, self.flash, serial)
        self.sensors = SensorBus(models, feed)
        self.sensors.on_sample = self._sample_period
        for part in faults.absent:
            self.sensors.fault(SENSORS[part], absent=True)
        for part in faults.nack_writes:
            self.sensors.fault(SENSORS[part], nack_writes=True)
        self.boots = 0
        self.resets: list[str] = []
        self.hung = False
        self._hang_at_s = faults.hang_at_s
        self._power_cycles = sorted(faults.power_cycles_at_s)
        self._blocks: dict[int, Peripheral] = {}
        self.dev = self._peripherals(watchdog_reset=False)
        for block in self.dev.blocks():
            self._map(block)
        self.dev.gpio.stuck_clocks = faults.sda_stuck_clocks
        self.core.watch(image)
        self._boot()

    def out(self, data: bytes) -> None:
        """UART0's transmitted bytes, to the host."""
        self.tx_bytes += len(data)
        self._host_out(data)

    def _sample_period(self) -> None:
        """A sample's read begins: the period since the last one is complete (its instructions, its cycles
        awake, the bytes the UART sent meanwhile)."""
        mark = (self.clock.cycles, self.clock.busy_cycles(), self.tx_bytes)
        if self._mark is not None:
            self.periods.append(Period(mark[0] - self._mark[0], mark[1] - self._mark[1], mark[2] - self._mark[2]))
        self._mark = mark

    def _peripherals(self, *, watchdog_reset: bool) -> Peripherals:
        return make_peripherals(
            self.clock,
            self.core,
            self.sensors,
            out=self.out,
            link_baud=self.link_baud,
            notice=self.notice,
            crystal=not self.faults.no_crystal,
            watchdog_reset=watchdog_reset,
        )

    def _map(self, block: Peripheral) -> None:
        """Maps the block's address range once; the callbacks find the block of the moment (a reset makes new
        ones at the same addresses)."""
        self._blocks[block.base] = block
        self.core.add_peripheral(_Indirect(self._blocks, block.base, block.size))

    def _boot(self) -> None:
        self.clock.set_cclk(IRC_HZ)  # the part starts on the IRC (UM10360 4.1)
        self.core.boot()
        self.boots += 1

    def reprogram(self, image: bytes) -> None:
        """A new image through the interface chip: programmed over the sectors it covers, the part reset."""
        check_image(image)
        self.flash.load(image)
        self.core.unwatch()
        self.core.watch(image)
        self.core.uc.ctl_remove_cache(0, FLASH_BYTES)  # the old code's translations
        self.reset("interface")

    def _power_on_ram(self) -> None:
        """SRAM powers up in no set pattern (what the boot_id at power-on is drawn from)."""
        for base, size in ((SRAM_BASE, SRAM_BYTES), *AHB_SRAM):
            self.core.uc.mem_write(base, os.urandom(size))

    def power_cycle(self) -> None:
        """Power off and on: RAM comes up in a new pattern, flash keeps what it held."""
        self._power_on_ram()
        self.reset("power-on")

    def reset(self, cause: str) -> None:
        """A reset of the part: registers and peripherals as at reset, RAM and flash as they were."""
        self.resets.append(cause)
        self.hung = False
        uart_rx = self.dev.uart0.rx_line
        stuck = self.dev.gpio.stuck_clocks
        self.dev = self._peripherals(watchdog_reset=cause.startswith("watchdog"))
        self.dev.uart0.rx_line.extend(uart_rx)  # bytes on their way from the host are still coming
        self.dev.gpio.stuck_clocks = stuck
        for block in self.dev.blocks():
            self._blocks[block.base] = block
        self._boot()

    # -- the loop's view -----------------------------------------------------------------------------------

    def service(self) -> None:
        """Brings the peripherals to now; their interrupt lines to the NVIC; a reset asked for, done."""
        self._timed_faults()
        d = self.dev
        d.uart0.update()
        d.i2c1.update()
        d.wdt.update()
        if d.timer0.irq_line():
            self.core.pending.add(TIMER0_IRQ)
        if d.uart0.irq_line():
            self.core.pending.add(UART0_IRQ)
        cause = self.core.reset_request or d.wdt.reset_request
        if cause is not None:
            self.reset(cause)

    def _timed_faults(self) -> None:
        now_s = self.clock.now_ns / 1e9
        if self._hang_at_s is not None and now_s >= self._hang_at_s:
            self._hang_at_s = None
            self.hung = True
            self.notice(f"the CPU hangs at {now_s:.3f} s (--fault hang-at-s), boot {self.boots}")
        if self._power_cycles and now_s >= self._power_cycles[0]:
            self._power_cycles.pop(0)
            self.power_cycle()

    def next_event_ns(self) -> float | None:
        d = self.dev
        faults = [
            self._hang_at_s * 1e9 if self._hang_at_s is not None else None,
            self._power_cycles[0] * 1e9 if self._power_cycles else None,
        ]
        times = [
            t
            for t in (
                d.timer0.next_match_ns(),
                d.uart0.next_event_ns(),
                d.i2c1.next_event_ns(),
                d.wdt.expires_ns(),
                *faults,
            )
            if t is not None
        ]
        return min(times) if times else None


class _Indirect(Peripheral):
    """The address range of a block whose model a reset replaces."""

    def __init__(self, blocks: dict[int, Peripheral], base: int, size: int) -> None:
        super().__init__(base, size)
        self._blocks = blocks

    def read(self, offset: int, width: int, pc: int) -> int:
        return self._blocks[self.base].read(offset, width, pc)

    def write(self, offset: int, width: int, value: int, pc: int) -> None:
        self._blocks[self.base].write(offset, width, value, pc)
