"""The boot ROM's IAP model (UM10360 32.8): the result codes and the flash rules an image must keep to, each
command called as the image calls it (a command table, a result table)."""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from unicorn.arm_const import UC_ARM_REG_LR, UC_ARM_REG_PC, UC_ARM_REG_R0, UC_ARM_REG_R1, UC_ARM_REG_SP

from hilstation.emu.clock import Clock
from hilstation.emu.cortex_m3 import CortexM3
from hilstation.emu.lpc1768.iap import ENTRY, FLASH_BYTES, PART_ID, SRAM_BASE, SRAM_BYTES, Flash, Iap, IapRom
from hilstation.emu.mmio import EmulatorError

SERIAL = (1, 2, 3, 4)
SRC = SRAM_BASE + 0x1000  # word-aligned RAM holding what is copied
CCLK_KHZ = 4000  # the clock at reset: the IRC


@pytest.fixture
def rom(tmp_path: Path) -> IapRom:
    clock = Clock(4e6)
    core = CortexM3(clock)
    core.add_memory(0, FLASH_BYTES)
    core.add_memory(SRAM_BASE, SRAM_BYTES)
    flash = Flash(core, tmp_path / "flash.bin")
    flash.load(b"\x00" * 64)  # sector 0 holds the image; the rest blank
    return IapRom(core, clock, flash, SERIAL)


def call(rom: IapRom, *command: int) -> tuple[Iap, tuple[int, ...]]:
    padded = (*command, 0, 0, 0, 0)[:5]
    return rom._run(padded)


def test_a_sector_is_written_only_after_a_prepare_and_is_protected_again_after(rom: IapRom) -> None:
    rom.core.uc.mem_write(SRC, bytes(range(256)))
    assert call(rom, 51, 0xE000, SRC, 256, CCLK_KHZ)[0] == Iap.SECTOR_NOT_PREPARED
    assert call(rom, 50, 14, 14)[0] == Iap.CMD_SUCCESS
    assert call(rom, 51, 0xE000, SRC, 256, CCLK_KHZ)[0] == Iap.CMD_SUCCESS
    assert rom.flash.read(0xE000, 256) == bytes(range(256))
    assert call(rom, 51, 0xE100, SRC, 256, CCLK_KHZ)[0] == Iap.SECTOR_NOT_PREPARED  # the copy ended the prepare
    assert call(rom, 52, 14, 14, CCLK_KHZ)[0] == Iap.SECTOR_NOT_PREPARED


def test_programming_only_clears_bits_and_erase_sets_them_again(rom: IapRom) -> None:
    rom.core.uc.mem_write(SRC, b"\x0f" * 256)
    call(rom, 50, 14, 14)
    call(rom, 51, 0xE000, SRC, 256, CCLK_KHZ)
    rom.core.uc.mem_write(SRC, b"\xf1" * 256)
    call(rom, 50, 14, 14)
    call(rom, 51, 0xE000, SRC, 256, CCLK_KHZ)
    assert rom.flash.read(0xE000, 256) == b"\x01" * 256  # 0x0f & 0xf1: a second write cannot set a bit
    assert call(rom, 53, 14, 14) == (Iap.SECTOR_NOT_BLANK, (0xE000, 0x01010101))
    call(rom, 50, 14, 14)
    assert call(rom, 52, 14, 14, CCLK_KHZ)[0] == Iap.CMD_SUCCESS
    assert call(rom, 53, 14, 14) == (Iap.CMD_SUCCESS, ())
    assert rom.flash.path is not None and rom.flash.path.read_bytes()[0xE000:0xF000] == b"\xff" * 4096  # kept


@pytest.mark.parametrize(
    ("command", "status"),
    [
        ((51, 0xE004, SRC, 256, CCLK_KHZ), Iap.DST_ADDR_ERROR),  # not on a 256-byte boundary
        ((51, 0xE000, SRC + 2, 256, CCLK_KHZ), Iap.SRC_ADDR_ERROR),  # not word-aligned
        ((51, 0xE000, 0x4000, 256, CCLK_KHZ), Iap.SRC_ADDR_NOT_MAPPED),  # from flash, not RAM
        ((51, 0xE000, SRC, 300, CCLK_KHZ), Iap.COUNT_ERROR),  # 256, 512, 1024 or 4096 only
        ((51, FLASH_BYTES, SRC, 256, CCLK_KHZ), Iap.DST_ADDR_NOT_MAPPED),
        ((50, 15, 14), Iap.INVALID_SECTOR),  # end before start
        ((50, 0, 30), Iap.INVALID_SECTOR),  # the LPC1768 has sectors 0-29
        ((52, 30, 30, CCLK_KHZ), Iap.INVALID_SECTOR),
        ((99,), Iap.INVALID_COMMAND),
    ],
)
def test_each_wrong_call_gets_its_status_code(rom: IapRom, command: tuple[int, ...], status: Iap) -> None:
    call(rom, 50, 14, 15)
    assert call(rom, *command)[0] == status


def test_the_part_id_and_the_serial_number(rom: IapRom) -> None:
    assert call(rom, 54) == (Iap.CMD_SUCCESS, (PART_ID,))
    assert call(rom, 58) == (Iap.CMD_SUCCESS, SERIAL)


def test_a_clock_figure_that_is_not_the_cpus_stops_the_run(rom: IapRom) -> None:
    call(rom, 50, 14, 14)
    with pytest.raises(EmulatorError, match="IAP given CCLK 96000 kHz, the CPU runs at 4000"):
        call(rom, 52, 14, 14, 96000)


def test_the_rom_entry_answers_a_call_through_its_tables(rom: IapRom) -> None:
    uc = rom.core.uc
    uc.mem_write(SRAM_BASE, struct.pack("<5I", 54, 0, 0, 0, 0))
    uc.reg_write(UC_ARM_REG_R0, SRAM_BASE)
    uc.reg_write(UC_ARM_REG_R1, SRAM_BASE + 0x40)
    uc.reg_write(UC_ARM_REG_SP, SRAM_BASE + 0x4000)
    uc.mem_write(0x100, struct.pack("<H", 0xE7FE))  # b . : where the call returns to
    uc.reg_write(UC_ARM_REG_LR, 0x101)
    uc.reg_write(UC_ARM_REG_PC, ENTRY | 1)
    rom.core.run_slice(20)  # from the entry: the hook runs the command, then bx lr
    assert struct.unpack("<2I", uc.mem_read(SRAM_BASE + 0x40, 8)) == (0, PART_ID)
    assert rom.calls == [(54, 0)] and rom.core.pc() == 0x100
