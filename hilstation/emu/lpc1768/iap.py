"""The boot ROM's in-application programming (UM10360 chapter 32, 32.8): the entry at 0x1FFF1FF1 and commands
50 prepare, 51 copy RAM to flash, 52 erase, 53 blank check, 54 read part ID and 58 read device serial number,
with their result codes and rules: a sector is written or erased only after a prepare (and is protected again
after), a copy goes to a 256-byte boundary from word-aligned RAM in 256, 512, 1024 or 4096 bytes, and
programming only clears bits (NOR flash: 1 -> 0). The flash content lives in a file, so it outlasts the
emulator (a power cycle keeps it, as the part does).
"""

from __future__ import annotations

import struct
from enum import IntEnum
from pathlib import Path

from unicorn.arm_const import UC_ARM_REG_R0, UC_ARM_REG_R1, UC_ARM_REG_SP

from hilstation.emu.clock import Clock
from hilstation.emu.cortex_m3 import CortexM3
from hilstation.emu.mmio import EmulatorError

ENTRY = 0x1FFF1FF0  # called as 0x1FFF1FF1 (Thumb)
ROM_BASE, ROM_SIZE = 0x1FFF0000, 0x2000
FLASH_BYTES = 512 * 1024
SRAM_BASE, SRAM_BYTES = 0x10000000, 32 * 1024
AHB_SRAM = ((0x2007C000, 16 * 1024), (0x20080000, 16 * 1024))
PART_ID = 0x26013F37  # LPC1768 (UM10360 32.8.5)
ERASE_NS = 100e6  # about 100 ms a sector: the HAL's watchdog margin is counted against it
PROGRAM_NS_PER_256 = 1e6
COPY_SIZES = (256, 512, 1024, 4096)


class Iap(IntEnum):
    """Status codes (UM10360 32.9)."""

    CMD_SUCCESS = 0
    INVALID_COMMAND = 1
    SRC_ADDR_ERROR = 2
    DST_ADDR_ERROR = 3
    SRC_ADDR_NOT_MAPPED = 4
    DST_ADDR_NOT_MAPPED = 5
    COUNT_ERROR = 6
    INVALID_SECTOR = 7
    SECTOR_NOT_BLANK = 8
    SECTOR_NOT_PREPARED = 9
    COMPARE_ERROR = 10
    BUSY = 11


def sector_span(sector: int) -> tuple[int, int]:
    """(start address, bytes) of a sector: 0-15 are 4 KiB, 16-29 32 KiB (UM10360 32.5)."""
    if sector < 16:
        return sector * 4096, 4096
    return 0x10000 + (sector - 16) * 32768, 32768


def sector_of(address: int) -> int:
    return address // 4096 if address < 0x10000 else 16 + (address - 0x10000) // 32768


class Flash:
    """The 512 KiB flash: in the core's memory, and in a file when one is given."""

    def __init__(self, core: CortexM3, path: Path | None) -> None:
        self.core, self.path = core, path

    def load(self, image: bytes) -> None:
        """Power-on: the file's content (blank if none), then the image programmed over the sectors it covers,
        as the mbed's drag-and-drop does; the parameter sectors past the image keep what they held."""
        content = bytearray(b"\xff" * FLASH_BYTES)
        if self.path is not None and self.path.exists():
            saved = self.path.read_bytes()
            if len(saved) != FLASH_BYTES:
                raise EmulatorError(f"{self.path}: {len(saved)} bytes, not a {FLASH_BYTES}-byte flash image")
            content[:] = saved
        last = sector_of(len(image) - 1)
        start, size = sector_span(last)
        content[: start + size] = b"\xff" * (start + size)
        content[: len(image)] = image
        self.core.uc.mem_write(0, bytes(content))
        self._save(0, len(content))

    def read(self, address: int, n: int) -> bytes:
        return bytes(self.core.uc.mem_read(address, n))

    def write(self, address: int, data: bytes) -> None:
        self.core.uc.mem_write(address, data)
        self._save(address, len(data))

    def _save(self, address: int, n: int) -> None:
        if self.path is None:
            return
        mode = "r+b" if self.path.exists() else "w+b"
        with self.path.open(mode) as f:
            if mode == "w+b":
                f.truncate(FLASH_BYTES)
            f.seek(address)
            f.write(self.read(address, n))


class IapRom:
    """The IAP entry point: a command table at R0, a result table at R1 (UM10360 32.8)."""

    def __init__(self, core: CortexM3, clock: Clock, flash: Flash, serial: tuple[int, int, int, int]) -> None:
        self.core, self.clock, self.flash, self.serial = core, clock, flash, serial
        self.prepared: set[int] = set()
        self.calls: list[tuple[int, int]] = []  # (command, status), for tests and the log
        core.add_memory(ROM_BASE, ROM_SIZE, b"\x00" * ROM_SIZE)
        core.uc.mem_write(ENTRY, struct.pack("<H", 0x4770))  # bx lr: the ROM returns once the hook has run
        core.hook_code(ENTRY, self.call)

    def call(self) -> None:
        uc = self.core.uc
        sp = int(uc.reg_read(UC_ARM_REG_SP))
        if sp > SRAM_BASE + SRAM_BYTES - 32:
            raise EmulatorError("IAP called with the stack in the top 32 bytes of RAM, which the ROM uses (32.3.2.7)")
        command_at, result_at = int(uc.reg_read(UC_ARM_REG_R0)), int(uc.reg_read(UC_ARM_REG_R1))
        command = struct.unpack("<5I", uc.mem_read(command_at, 20))
        status, out = self._run(command)
        uc.mem_write(result_at, struct.pack(f"<{1 + len(out)}I", int(status), *out))
        self.calls.append((command[0], int(status)))  # the bx lr at ENTRY then returns to the caller

    def _run(self, c: tuple[int, ...]) -> tuple[Iap, tuple[int, ...]]:
        code = c[0]
        if code == 50:
            return self._prepare(c[1], c[2]), ()
        if code == 51:
            return self._copy(c[1], c[2], c[3], c[4]), ()
        if code == 52:
            return self._erase(c[1], c[2], c[3]), ()
        if code == 53:
            return self._blank_check(c[1], c[2])
        if code == 54:
            return Iap.CMD_SUCCESS, (PART_ID,)
        if code == 58:
            return Iap.CMD_SUCCESS, self.serial
        return Iap.INVALID_COMMAND, ()

    @staticmethod
    def _sectors(start: int, end: int) -> range | None:
        if not 0 <= start <= end <= 29:
            return None
        return range(start, end + 1)

    def _prepare(self, start: int, end: int) -> Iap:
        sectors = self._sectors(start, end)
        if sectors is None:
            return Iap.INVALID_SECTOR
        self.prepared.update(sectors)
        return Iap.CMD_SUCCESS

    def _check_clock(self, cclk_khz: int) -> None:
        actual = self.clock.cclk_hz / 1000
        if abs(cclk_khz - actual) > 0.01 * actual:
            raise EmulatorError(f"IAP given CCLK {cclk_khz} kHz, the CPU runs at {actual:.0f}: flash timing off (32.8)")

    def _copy(self, dst: int, src: int, count: int, cclk_khz: int) -> Iap:
        if dst % 256:
            return Iap.DST_ADDR_ERROR
        if src % 4:
            return Iap.SRC_ADDR_ERROR
        if not (src >= SRAM_BASE and src + count <= SRAM_BASE + SRAM_BYTES) and not any(
            base <= src and src + count <= base + size for base, size in AHB_SRAM
        ):
            return Iap.SRC_ADDR_NOT_MAPPED
        if count not in COPY_SIZES:
            return Iap.COUNT_ERROR
        if dst < 0 or dst + count > FLASH_BYTES:
            return Iap.DST_ADDR_NOT_MAPPED
        sectors = {sector_of(dst), sector_of(dst + count - 1)}
        if not sectors <= self.prepared:
            return Iap.SECTOR_NOT_PREPARED
        self._check_clock(cclk_khz)
        new = bytes(self.core.uc.mem_read(src, count))
        old = self.flash.read(dst, count)
        self.flash.write(dst, bytes(a & b for a, b in zip(old, new, strict=True)))  # bits only cleared
        self.prepared -= sectors  # protected again (32.8.2)
        self.clock.skip_to(self.clock.now_ns + PROGRAM_NS_PER_256 * count / 256)
        return Iap.CMD_SUCCESS

    def _erase(self, start: int, end: int, cclk_khz: int) -> Iap:
        sectors = self._sectors(start, end)
        if sectors is None:
            return Iap.INVALID_SECTOR
        if not set(sectors) <= self.prepared:
            return Iap.SECTOR_NOT_PREPARED
        self._check_clock(cclk_khz)
        for s in sectors:
            address, size = sector_span(s)
            self.flash.write(address, b"\xff" * size)
        self.prepared -= set(sectors)
        self.clock.skip_to(self.clock.now_ns + ERASE_NS * len(sectors))
        return Iap.CMD_SUCCESS

    def _blank_check(self, start: int, end: int) -> tuple[Iap, tuple[int, ...]]:
        sectors = self._sectors(start, end)
        if sectors is None:
            return Iap.INVALID_SECTOR, ()
        for s in sectors:
            address, size = sector_span(s)
            data = self.flash.read(address, size)
            for i in range(0, size, 4):
                word = struct.unpack_from("<I", data, i)[0]
                if word != 0xFFFFFFFF:
                    return Iap.SECTOR_NOT_BLANK, (address + i, word)
        return Iap.CMD_SUCCESS, ()
