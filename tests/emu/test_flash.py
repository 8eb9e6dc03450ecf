"""`hilstation flash`: the image onto the mbed's drive and the board back, tested against a folder standing for
the drive and the emulated LPC1768 standing for the board (its interface chip programs a .bin copied there)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.conftest import hilstation
from tests.emu.board import EmuBoard, lpc1768_build

pytestmark = [pytest.mark.hardware_emulation, pytest.mark.xdist_group("lpc1768-emu")]


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    return lpc1768_build(tmp_path_factory)


def _drive(tmp_path: Path) -> Path:
    drive = tmp_path / "MBED"
    drive.mkdir()
    (drive / "MBED.HTM").write_text("<html>mbed interface</html>\n")
    return drive


def test_flash_copies_the_image_and_waits_for_the_board_to_come_back(build: tuple[Path, Path], tmp_path: Path) -> None:
    image, models = build
    drive = _drive(tmp_path)
    board = EmuBoard.start(image, models, tmp_path, drive=drive)
    try:
        proc = hilstation("flash", str(image), "--drive", str(drive), "--port", board.path, "--timeout", "60s")
    finally:
        code, err = board.stop()
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (drive / image.name).read_bytes() == image.read_bytes()
    assert not list(drive.glob("*.part"))
    assert "the board came back in" in proc.stdout and "mbed-LPC1768 uid" in proc.stdout, proc.stdout
    assert f"programmed {image.stat().st_size:,} bytes from the drive, reset" in err, err
    assert board.stats()["resets"] == ["interface"], board.stats()
    assert code == 0, err


def test_an_image_the_boot_rom_would_not_run_is_not_copied(build: tuple[Path, Path], tmp_path: Path) -> None:
    image, _ = build
    drive = _drive(tmp_path)
    broken = bytearray(image.read_bytes())
    broken[28:32] = bytes(4)
    bad = tmp_path / "bad.bin"
    bad.write_bytes(bytes(broken))
    proc = hilstation("flash", str(bad), "--drive", str(drive))
    assert proc.returncode != 0 and "checksum" in proc.stderr and "nothing was copied" in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1 and sorted(p.name for p in drive.iterdir()) == ["MBED.HTM"]


def test_a_folder_that_is_not_an_mbed_drive_is_refused(build: tuple[Path, Path], tmp_path: Path) -> None:
    image, _ = build
    proc = hilstation("flash", str(image), "--drive", str(tmp_path))
    assert proc.returncode == 2 and "no MBED.HTM" in proc.stderr, proc.stderr
    assert not list(tmp_path.glob("*.bin"))
