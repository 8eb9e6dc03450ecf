"""The Cortex-M3 core on the Unicorn engine: memory, peripherals' registers, instruction count, exceptions.

Unicorn (QEMU's CPU emulation as a library) runs the Thumb-2 instructions; what QEMU's board models would
add around the core is here, as the ARMv7-M Architecture Reference Manual (ARM DDI 0403E, "ARMv7-M ARM")
describes it for what the image uses:
- exception entry (B1.5.6: the eight-word frame on the main stack, aligned to 8 bytes with bit 9 of the
  stacked xPSR saying so, EXC_RETURN in LR, IPSR the exception number) and return (B1.5.8), which Unicorn
  leaves to its user: it reports the return as its interrupt 8 (EXCP_EXCEPTION_EXIT);
- WFI (B1.5.19): the core sleeps until an interrupt is pending, even one PRIMASK masks;
- the instruction count, from a hook on every translated block, which is the clock (clock.py).
Registers of peripherals are memory-mapped blocks (mmio.py); an address outside every block and every
memory stops the run with the address and the PC.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any

from unicorn import (
    UC_ARCH_ARM,
    UC_ERR_FETCH_UNMAPPED,
    UC_ERR_READ_UNMAPPED,
    UC_ERR_WRITE_UNMAPPED,
    UC_HOOK_BLOCK,
    UC_HOOK_CODE,
    UC_HOOK_INTR,
    UC_HOOK_MEM_INVALID,
    UC_MODE_MCLASS,
    UC_MODE_THUMB,
    UC_PROT_ALL,
    Uc,
    UcError,
)
from unicorn.arm_const import (
    UC_ARM_REG_IPSR,
    UC_ARM_REG_LR,
    UC_ARM_REG_PC,
    UC_ARM_REG_PRIMASK,
    UC_ARM_REG_R0,
    UC_ARM_REG_R1,
    UC_ARM_REG_R2,
    UC_ARM_REG_R3,
    UC_ARM_REG_R12,
    UC_ARM_REG_SP,
    UC_ARM_REG_XPSR,
    UC_CPU_ARM_CORTEX_M3,
)

from hilstation.emu.clock import Clock
from hilstation.emu.mmio import EmulatorError, Peripheral, UnmodelledAccessError

FRAME_REGS = (UC_ARM_REG_R0, UC_ARM_REG_R1, UC_ARM_REG_R2, UC_ARM_REG_R3, UC_ARM_REG_R12, UC_ARM_REG_LR)
EXC_RETURN_THREAD_MSP = 0xFFFFFFF9
EXCP_EXCEPTION_EXIT = 8  # QEMU's exception number for a branch to EXC_RETURN in handler mode
WFI = 0xBF30
CPSIE_I = 0xB662
XPSR_T = 1 << 24
XPSR_SPALIGN = 1 << 9
IRQ_BASE = 16  # exception number of IRQ 0


def instructions_in(code: bytes) -> int:
    """Thumb-2 instructions in a block of code: a halfword whose top five bits are 0b11101, 0b11110 or 0b11111
    starts a 32-bit instruction (ARMv7-M ARM A5.1)."""
    n = i = 0
    while i + 1 < len(code):
        hw = code[i] | (code[i + 1] << 8)
        i += 4 if (hw >> 11) >= 0x1D else 2
        n += 1
    return n


class CortexM3:
    """One core: Unicorn, the clock, the memory regions and peripheral blocks, pending and active exceptions."""

    def __init__(self, clock: Clock) -> None:
        self.clock = clock
        self.uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS)
        self.uc.ctl_set_cpu_model(UC_CPU_ARM_CORTEX_M3)
        self.pending: set[int] = set()  # IRQ numbers
        self.enabled: set[int] = set()
        self.active: list[int] = []  # exception numbers, innermost last
        self.sleeping = False
        self._resume = 0
        self._watching: list[int] = []
        self._block: tuple[int, int] | None = None  # the translated block running
        self.stop_at = 0  # clock.cycles at which the running slice ends
        self.reset_request: str | None = None
        self.error: BaseException | None = None
        self._blocks: dict[tuple[int, int], int] = {}
        self.uc.hook_add(UC_HOOK_BLOCK, self._on_block)
        self.uc.hook_add(UC_HOOK_INTR, self._on_interrupt)
        self.uc.hook_add(UC_HOOK_MEM_INVALID, self._on_invalid)

    # -- memory and registers ----------------------------------------------------------------------------

    def add_memory(self, base: int, size: int, content: bytes = b"", prot: int = UC_PROT_ALL) -> None:
        self.uc.mem_map(base, size, prot)
        if content:
            self.uc.mem_write(base, content)

    def add_peripheral(self, p: Peripheral) -> None:
        def read(uc: Any, offset: int, size: int, _: Any) -> int:
            return int(self._guard(lambda: p.read(offset, size, self.pc()), 0))

        def write(uc: Any, offset: int, size: int, value: int, _: Any) -> None:
            self._guard(lambda: p.write(offset, size, value, self.pc()), None)

        self.uc.mmio_map(p.base, p.size, read, None, write, None)

    def _guard(self, access: Callable[[], Any], default: Any) -> Any:
        """A model's exception stops the run (re-raised by run_slice): Unicorn cannot carry it through C."""
        try:
            return access()
        except BaseException as exc:
            if isinstance(exc, UnmodelledAccessError) and self._block is not None:
                start, size = self._block
                exc = exc.within(start, start + size - 1)
            self.error = self.error or exc
            self.uc.emu_stop()
            return default

    def hook_code(self, address: int, fn: Callable[[], None]) -> None:
        """fn() before the instruction at address executes (the boot ROM's entry points)."""
        self.uc.hook_add(UC_HOOK_CODE, lambda uc, a, s, d: self._guard(fn, None), begin=address, end=address)

    def watch(self, image: bytes) -> None:
        """Hooks every halfword of the image that reads as WFI or CPSIE I (a hook on a literal or half of a
        32-bit instruction never fires): the core sleeps at a WFI, and an interrupt pending at a CPSIE I is
        taken right after it, where the architecture takes it (ARMv7-M ARM B5.2.1), not a slice later. A new
        image (unwatch first) gets its own hooks."""
        for offset in range(0, len(image) - 1, 2):
            hw = image[offset] | (image[offset + 1] << 8)
            hook = {WFI: self._on_wfi, CPSIE_I: self._on_cpsie}.get(hw)
            if hook is not None:
                self._watching.append(self.uc.hook_add(UC_HOOK_CODE, hook, begin=offset, end=offset))

    def unwatch(self) -> None:
        for handle in self._watching:
            self.uc.hook_del(handle)
        self._watching.clear()

    def pc(self) -> int:
        return int(self.uc.reg_read(UC_ARM_REG_PC))

    def read_u32(self, address: int) -> int:
        return int(struct.unpack("<I", self.uc.mem_read(address, 4))[0])

    # -- hooks -------------------------------------------------------------------------------------------

    def _on_block(self, uc: Any, address: int, size: int, _: Any) -> None:
        if self.clock.cycles >= self.stop_at:
            uc.emu_stop()  # before this block runs: it is counted when it does
            return
        key = self._block = (address, size)
        n = self._blocks.get(key)
        if n is None:
            n = self._blocks[key] = instructions_in(bytes(uc.mem_read(address, size)))
        self.clock.cycles += n

    def _on_wfi(self, uc: Any, address: int, size: int, _: Any) -> None:
        # the hook runs before the instruction: the core sleeps here and resumes after it (wake)
        self.sleeping = True
        self._resume = address + size
        uc.emu_stop()

    def _on_cpsie(self, uc: Any, address: int, size: int, _: Any) -> None:
        if self.deliverable() is None:
            return  # nothing waits: the instruction runs as it is
        uc.reg_write(UC_ARM_REG_PRIMASK, 0)  # the CPSIE I done here, then out to take the interrupt after it
        uc.reg_write(UC_ARM_REG_PC, (address + size) | 1)
        uc.emu_stop()

    def wake(self) -> None:
        """Leaves WFI: execution goes on after it (an interrupt taken now returns there)."""
        self.sleeping = False
        self.uc.reg_write(UC_ARM_REG_PC, self._resume | 1)

    def _on_invalid(self, uc: Any, access: int, address: int, size: int, value: int, _: Any) -> bool:
        self.error = self.error or UnmodelledAccessError(
            f"{8 * size}-bit access to an unmapped address", address, self.pc()
        )
        return False

    def _on_interrupt(self, uc: Any, intno: int, _: Any) -> None:
        if intno == EXCP_EXCEPTION_EXIT:
            self._guard(self._exception_return, None)
            return
        self.error = self.error or EmulatorError(f"CPU exception {intno} at PC 0x{self.pc():08X} (a fault)")
        uc.emu_stop()

    # -- exceptions --------------------------------------------------------------------------------------

    def stop_soon(self) -> None:
        """Ends the running slice at the next block: an interrupt became pending, a reset was asked for."""
        self.stop_at = self.clock.cycles

    def deliverable(self) -> int | None:
        """The IRQ the core would take now (enabled, pending, not active; one priority level: no nesting)."""
        if self.active:
            return None
        ready = self.pending & self.enabled
        return min(ready) if ready else None

    def wakes(self) -> bool:
        """WFI ends on an enabled pending interrupt, PRIMASK or not (ARMv7-M ARM B1.5.19)."""
        return bool(self.pending & self.enabled)

    def masked(self) -> bool:
        return bool(int(self.uc.reg_read(UC_ARM_REG_PRIMASK)) & 1)

    def enter(self, irq: int) -> None:
        """Exception entry for IRQ irq (ARMv7-M ARM B1.5.6), from thread mode."""
        uc = self.uc
        sp = int(uc.reg_read(UC_ARM_REG_SP))
        xpsr = int(uc.reg_read(UC_ARM_REG_XPSR)) | XPSR_T
        frame_sp = (sp - 32) & ~7
        if (sp - 32) & 4:
            xpsr |= XPSR_SPALIGN
        frame = [int(uc.reg_read(r)) for r in FRAME_REGS] + [self.pc(), xpsr]
        uc.mem_write(frame_sp, struct.pack("<8I", *frame))
        uc.reg_write(UC_ARM_REG_SP, frame_sp)
        uc.reg_write(UC_ARM_REG_LR, EXC_RETURN_THREAD_MSP)
        uc.reg_write(UC_ARM_REG_IPSR, IRQ_BASE + irq)
        self.pending.discard(irq)
        self.active.append(IRQ_BASE + irq)
        uc.reg_write(UC_ARM_REG_PC, self.read_u32(4 * (IRQ_BASE + irq)) | 1)

    def _exception_return(self) -> None:
        uc = self.uc
        exc_return = self.pc() | 1
        if exc_return != EXC_RETURN_THREAD_MSP or not self.active:
            raise EmulatorError(f"exception return 0x{exc_return:08X} the model does not take (main stack only)")
        sp = int(uc.reg_read(UC_ARM_REG_SP))
        frame = struct.unpack("<8I", uc.mem_read(sp, 32))
        for reg, value in zip(FRAME_REGS, frame[:6], strict=True):
            uc.reg_write(reg, value)
        xpsr = frame[7]
        uc.reg_write(UC_ARM_REG_SP, sp + 32 + (4 if xpsr & XPSR_SPALIGN else 0))
        uc.reg_write(UC_ARM_REG_XPSR, xpsr & ~XPSR_SPALIGN)
        uc.reg_write(UC_ARM_REG_IPSR, 0)
        self.active.pop()
        uc.reg_write(UC_ARM_REG_PC, frame[6] | 1)
        self.stop_soon()  # another pending IRQ is taken at once (tail-chaining, B1.5.12)

    # -- running -----------------------------------------------------------------------------------------

    def boot(self) -> None:
        """Reset entry (ARMv7-M ARM B1.5.5): SP from the vector table's word 0, PC from word 1, thread mode."""
        uc = self.uc
        for reg in (UC_ARM_REG_R0, UC_ARM_REG_R1, UC_ARM_REG_R2, UC_ARM_REG_R3, UC_ARM_REG_R12, UC_ARM_REG_LR):
            uc.reg_write(reg, 0)
        uc.reg_write(UC_ARM_REG_PRIMASK, 0)
        uc.reg_write(UC_ARM_REG_SP, self.read_u32(0))
        uc.reg_write(UC_ARM_REG_XPSR, XPSR_T)
        uc.reg_write(UC_ARM_REG_PC, self.read_u32(4) | 1)
        self.pending.clear()
        self.enabled.clear()
        self.active.clear()
        self.sleeping = False
        self.reset_request = None

    def run_slice(self, max_cycles: int) -> None:
        """Runs until max_cycles more instructions, a WFI, a reset request or an interrupt to take."""
        self.stop_at = self.clock.cycles + max_cycles
        try:
            self.uc.emu_start(self.pc() | 1, 0xFFFFFFFF)
        except UcError as exc:
            if self.error is None:
                self.error = _memory_error(exc, self.pc())
        if self.error is not None:
            error, self.error = self.error, None
            raise error


def _memory_error(exc: UcError, pc: int) -> EmulatorError:
    what = {
        UC_ERR_READ_UNMAPPED: "read of an unmapped address",
        UC_ERR_WRITE_UNMAPPED: "write of an unmapped address",
        UC_ERR_FETCH_UNMAPPED: "instruction fetch from an unmapped address",
    }.get(exc.errno)
    if what is not None:
        return UnmodelledAccessError(what, pc, pc)
    return EmulatorError(f"the emulated CPU stopped: {exc} (PC 0x{pc:08X})")
