"""Memory-mapped registers: a peripheral is a block of named registers, each with its manual reference.

An access to an address of the block that no register claims, a write to a read-only register, a read of a
write-only one, or an access of a width the register does not take stops the emulated run with the address
and the PC (UnmodelledAccessError): a register the image touches that the model does not know must never read as
zero, or a HAL bug would pass for a working board.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from hilstation.errors import HilstationError

Reader = Callable[[], int]
Writer = Callable[[int], None]


class EmulatorError(HilstationError):
    """The emulated board cannot go on: an image it cannot run, an access it does not model."""

    exit_code = 3


class UnmodelledAccessError(EmulatorError):
    """The image accessed an address or a register in a way no model covers."""

    def __init__(self, what: str, address: int, pc: int, pc_end: int | None = None) -> None:
        where = (
            f"PC 0x{pc:08X}" if pc_end is None else f"PC in 0x{pc:08X}-0x{pc_end:08X}, the block that made the access"
        )
        super().__init__(f"{what} at 0x{address:08X} ({where})")
        self.what, self.address, self.pc = what, address, pc

    def within(self, start: int, end: int) -> UnmodelledAccessError:
        """The same, placed in the block of instructions start..end (the emulator knows the PC of a block's
        start only, not of the instruction in it that made the access)."""
        return UnmodelledAccessError(self.what, self.address, start, end)


@dataclass(frozen=True)
class Register:
    """One register: its name, offset in the block, the manual's reference, and what a read and a write do
    (None: that direction is not allowed)."""

    name: str
    offset: int
    ref: str
    read: Reader | None
    write: Writer | None
    widths: tuple[int, ...] = (4,)


class Peripheral:
    """A block of registers at base..base+size; subclasses add their registers in __init__."""

    name = "peripheral"

    def __init__(self, base: int, size: int) -> None:
        self.base = base
        self.size = size
        self.registers: dict[int, Register] = {}

    def add(
        self,
        name: str,
        offset: int,
        ref: str,
        read: Reader | None = None,
        write: Writer | None = None,
        *,
        widths: tuple[int, ...] = (4,),
    ) -> None:
        if offset in self.registers:  # two registers at one offset (RBR/THR) are one entry with both directions
            raise ValueError(f"{self.name}: offset 0x{offset:X} given twice")
        self.registers[offset] = Register(name, offset, ref, read, write, widths)

    def read(self, offset: int, width: int, pc: int) -> int:
        reg = self._register(offset, width, pc, "read")
        if reg.read is None:
            raise UnmodelledAccessError(f"read of write-only {self.name}.{reg.name}", self.base + offset, pc)
        return reg.read() & ((1 << (8 * width)) - 1)

    def write(self, offset: int, width: int, value: int, pc: int) -> None:
        reg = self._register(offset, width, pc, "write")
        if reg.write is None:
            raise UnmodelledAccessError(f"write of read-only {self.name}.{reg.name}", self.base + offset, pc)
        reg.write(value)

    def _register(self, offset: int, width: int, pc: int, how: str) -> Register:
        reg = self.registers.get(offset)
        if reg is None:
            raise UnmodelledAccessError(f"{how} of an unmodelled {self.name} register", self.base + offset, pc)
        if width not in reg.widths:
            raise UnmodelledAccessError(f"{8 * width}-bit {how} of {self.name}.{reg.name}", self.base + offset, pc)
        return reg

    def listing(self) -> list[tuple[int, str, str]]:
        """(address, NAME, reference) of every register modelled, by address."""
        return [(self.base + r.offset, r.name, r.ref) for r in sorted(self.registers.values(), key=lambda r: r.offset)]
