"""Every register the emulated LPC1768 models, with its reference, as docs/emulator.md lists them.

`python -m hilstation.emu.lpc1768.registers` prints the table; tests/emu checks that the docs hold it as
printed, so the list and the models cannot drift apart. An access to any other address stops the run.
"""

from __future__ import annotations

import sys

from hilstation.emu.clock import Clock
from hilstation.emu.cortex_m3 import CortexM3
from hilstation.emu.lpc1768.i2c1 import I2c1
from hilstation.emu.lpc1768.pins import Gpio0, PinConnect
from hilstation.emu.lpc1768.syscon import IRC_HZ, SystemControl
from hilstation.emu.lpc1768.timer0 import Timer0
from hilstation.emu.lpc1768.uart0 import Uart0
from hilstation.emu.lpc1768.wdt import Watchdog
from hilstation.emu.mmio import Peripheral
from hilstation.emu.ppb import DataWatchpoint, SystemControlSpace


def modelled() -> list[Peripheral]:
    """One of each model, unconnected (what registers they hold does not depend on the board)."""
    clock = Clock(IRC_HZ)
    core = CortexM3(clock)
    syscon = SystemControl(clock)
    pins = PinConnect()
    gpio = Gpio0(pins)
    scs = SystemControlSpace(core)
    return [
        syscon,
        Watchdog(clock),
        Timer0(clock, syscon),
        Uart0(clock, syscon, lambda data: None, 115200, lambda line: None),
        pins,
        I2c1(clock, syscon, pins, gpio, bus=None),  # type: ignore[arg-type]  # the listing reads no sensor
        gpio,
        scs,
        DataWatchpoint(core, scs),
    ]


def markdown_table() -> str:
    lines = ["| block | address | register | reference |", "|---|---|---|---|"]
    for block in modelled():
        for address, name, ref in block.listing():
            lines.append(f"| {block.name} | `0x{address:08X}` | {name} | {ref} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.stdout.write(markdown_table())
