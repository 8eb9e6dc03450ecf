"""Every register the emulated LPC1768 models, with its reference, as docs/emulator.md lists them.

`python -m hilstation.emu.lpc1768.registers` prints the table; tests/emu checks that the docs hold it as
printed, so the list and the models cannot drift apart. An access to any other address stops the run.
"""

from __future__ import annotations

import sys
from typing import Any

from hilstation.emu.clock import Clock
from hilstation.emu.cortex_m3 import CortexM3
from hilstation.emu.lpc1768.board import make_peripherals
from hilstation.emu.lpc1768.syscon import IRC_HZ
from hilstation.emu.mmio import Peripheral


def modelled() -> list[Peripheral]:
    """One of each model, as the board makes them (what registers they hold does not depend on the board)."""
    clock = Clock(IRC_HZ)
    no_sensors: Any = None  # the listing reads no sensor
    p = make_peripherals(clock, CortexM3(clock), no_sensors, out=lambda data: None, link_baud=115200, notice=print)
    return p.blocks()


def markdown_table() -> str:
    lines = ["| block | address | register | reference |", "|---|---|---|---|"]
    for block in sorted(modelled(), key=lambda b: b.base):  # by address
        for address, name, ref in block.listing():
            lines.append(f"| {block.name} | `0x{address:08X}` | {name} | {ref} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.stdout.write(markdown_table())
