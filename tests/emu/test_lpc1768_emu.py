"""The .bin a user drags onto the mbed, run on the emulated LPC1768 (hilstation/emu/): the host tools against
it unchanged, the HAL's error paths under board faults, and a register the image touches outside the models
stopping the run with its address and PC."""

from __future__ import annotations

import contextlib
import json
import re
import struct
import time
from pathlib import Path

import numpy as np
import pytest

from hilstation.device import DeviceSession
from hilstation.device.errors import DeviceError
from hilstation.filters.board import params_from_board
from hilstation.filters.chain import run_chain
from hilstation.log.reader import load_capture
from hilstation.protocol import PARAM_SPECS
from hilstation.protocol.messages import SampleFlag
from hilstation.sim.identity import ACCEL_LSB_PER_G, GYRO_LSB_PER_DPS
from tests.conftest import SUMMARY, hilstation
from tests.emu.board import EmuBoard, lpc1768_build
from tests.fw.device import HANDSHAKE_S
from tests.loop.conftest import TUNED, write_record

pytestmark = [pytest.mark.hardware_emulation, pytest.mark.xdist_group("lpc1768-emu")]

RECORD = np.dtype([("gyro", "<i2", (3,)), ("accel", "<i2", (3,)), ("temp", "<i2")])
PERIOD_S = 0.01


@pytest.fixture(scope="module")
def build(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    return lpc1768_build(tmp_path_factory)


@pytest.fixture(scope="module")
def feed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("emu-feed") / "paper-2m.bin"
    proc = hilstation("sensor-feed", str(path), "--profile", "paper", "--seed", "7", "--duration", "2m")
    assert proc.returncode == 0, proc.stderr
    return path


def _worst_angle_error(s: np.ndarray, records: np.ndarray) -> float:
    seq = s["sample_seq"].astype(np.int64)
    defaults = {spec.id: spec.default_bits for spec in PARAM_SPECS}
    params = params_from_board(
        defaults, ts_s=PERIOD_S, gyro_lsb_per_dps=GYRO_LSB_PER_DPS, accel_lsb_per_g=ACCEL_LSB_PER_G
    )
    ref = run_chain(params, records["gyro"][: seq[-1] + 1], records["accel"][: seq[-1] + 1])
    return max(
        float(np.max(np.abs(s["pitch_deg"].astype(np.float64) - ref.pitch_deg[seq]))),
        float(np.max(np.abs(s["roll_deg"].astype(np.float64) - ref.roll_deg[seq]))),
    )


def test_the_image_answers_probe_capture_push_save_reboot_verify_and_conform(
    build: tuple[Path, Path], feed: Path, tmp_path: Path
) -> None:
    image, models = build
    board = EmuBoard.start(image, models, tmp_path, sensors=feed)
    try:
        proc = hilstation("probe", "--port", board.path, cwd=tmp_path)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "mbed-LPC1768 on" in proc.stdout and "ITG3200 + ADXL345 at 100 Hz" in proc.stdout, proc.stdout
        assert re.search(r"\(100\.00 Hz\) in [\d.]+ s; 0 lost, 0 link errors", proc.stdout), proc.stdout

        # a capture: every sample, the counts being the feed's records in order, the angles the Python chain's
        out = tmp_path / "emu.mcap"
        proc = hilstation("capture", "--port", board.path, "--duration", "10s", "--out", str(out), cwd=tmp_path)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        c = load_capture(out)
        s = c.samples
        records = np.fromfile(feed, dtype=RECORD)
        assert c.lost_samples == 0 and len(s) >= 990, (c.lost_samples, len(s))
        assert c.device["board_name"] == "mbed-LPC1768"
        seq = s["sample_seq"].astype(np.int64)
        assert np.array_equal(np.diff(seq), np.ones(len(seq) - 1, dtype=np.int64))
        # the probe's stream read the first records: the capture's sample k is the record the board read k-th
        first = int(seq[0])
        assert np.array_equal(s["gyro_raw_lsb"], records["gyro"][seq]), first
        assert np.array_equal(s["accel_raw_lsb"], records["accel"][seq])
        assert np.array_equal(s["temp_raw_lsb"], records["temp"][seq])
        worst = _worst_angle_error(s, records)
        assert worst < 1e-6, worst

        # push, save, reboot: the values come back from the emulated flash after the reset
        record = write_record(tmp_path / "tuned.json", TUNED)
        proc = hilstation("push", "--port", board.path, "--any-board", str(record), "--save", "--reboot", cwd=tmp_path)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert f"read back after reboot: all {len(PARAM_SPECS)}" in proc.stdout, proc.stdout

        proc = hilstation("verify", "--port", board.path, "--duration", "5s", "--json", cwd=tmp_path)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        verdict = json.loads(proc.stdout)
        assert verdict["passed"] and verdict["compared"] >= 450, verdict
        assert verdict["parameters"]["cf_b"] == pytest.approx(0.99)

        proc = hilstation("protocol", "conform", "--port", board.path, cwd=tmp_path)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        assert "FAIL" not in proc.stdout and "PASS" in proc.stdout, proc.stdout
    finally:
        code, err = board.stop()
    assert code == 0, err
    stats = board.stats()
    # the REBOOTs (push --reboot, conform's) through SCB_AIRCR; never the watchdog
    assert stats["resets"] and set(stats["resets"]) == {"software"}, stats
    assert [c for c, status in stats["iap_calls"] if status != 0] == [], stats["iap_calls"]
    # the CPU budget of a 10 ms period (960,000 cycles at 96 MHz): instructions, and cycles awake with the busy
    # waits on the I2C wire, with the stream on and off (docs/firmware.md, beside QEMU's figures)
    periods = stats["periods"]
    on, off = periods["streaming"], periods["stream_off"]
    assert on["periods"] >= 900 and off["periods"] >= 100, periods
    assert off["median_instructions"] < on["median_instructions"] < 20_000, periods
    assert on["median_busy_cycles"] < 0.1 * 960_000, periods
    SUMMARY.append(
        f"LPC1768 image on the emulator, a 10 ms period: {off['median_instructions']:,.0f} instructions with the "
        f"stream off, {on['median_instructions']:,.0f} streaming (median), largest {on['max_instructions']:,.0f}; "
        f"awake {on['median_busy_cycles']:,.0f} cycles of 960,000 streaming (the I2C wire's waits included)"
    )
    SUMMARY.append(
        f"LPC1768 image on the emulator: capture of {len(s)} samples, 0 lost, counts = the feed's records, "
        f"pitch/roll vs the Python chain within {worst:.1e} deg; push --save --reboot read back all "
        f"{len(PARAM_SPECS)}; verify PASS on {verdict['compared']}; conform all PASS; "
        f"{stats['emulated_s']:.0f} s emulated in {stats['wall_s']:.0f} s"
    )


def _info(path: str, timeout_s: float = HANDSHAKE_S) -> tuple[int, int, int]:
    """(boot_id, gyro chip id, accel chip id) from DEVICE_INFO."""
    with DeviceSession(path, handshake_timeout_s=timeout_s) as session:
        info = session.info
        return info.boot_id, info.gyro_chip_id, info.accel_chip_id


@pytest.mark.parametrize(
    ("fault", "ids", "stale"),
    [
        ("absent=gyro", (0, 0xE5), SampleFlag.GYRO_STALE),
        ("absent=accel", (0x69, 0), SampleFlag.ACCEL_STALE),
        ("nack-writes=accel", (0x69, 0), SampleFlag.ACCEL_STALE),  # its set-up refused: never measuring
        ("sda-stuck=5", (0x69, 0xE5), 0),  # the bus freed before the first transfer: both parts found
    ],
)
def test_a_board_fault_is_met_as_the_hal_says(
    build: tuple[Path, Path], tmp_path: Path, fault: str, ids: tuple[int, int], stale: int
) -> None:
    image, models = build
    board = EmuBoard.start(image, models, tmp_path, faults=(fault,))
    out = tmp_path / "fault.mcap"
    try:
        _, gyro, accel = _info(board.path)
        proc = hilstation("capture", "--port", board.path, "--duration", "2s", "--out", str(out), cwd=tmp_path)
    finally:
        board.stop()
    assert (gyro, accel) == ids, (fault, hex(gyro), hex(accel))  # DEVICE_INFO's chip ids: 0 for a part not found
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = load_capture(out).samples
    # every sample says which part failed (its value repeated, stale), and streams on: the main loop never stops
    assert len(s) >= 190 and set(np.unique(s["sample_flags"]).tolist()) == {int(stale)}, np.unique(s["sample_flags"])
    if not stale:
        assert (s["accel_raw_lsb"] == [0, 0, 256]).all()  # the level board at rest the feedless parts measure
    assert board.stats()["resets"] == [], board.stats()


def test_a_hung_cpu_is_reset_by_the_watchdog_and_boots_with_a_new_boot_id(
    build: tuple[Path, Path], tmp_path: Path
) -> None:
    image, models = build
    board = EmuBoard.start(image, models, tmp_path, faults=("hang-at-s=3",))
    try:
        before, _, _ = _info(board.path)
        # the watchdog's 2 s after the hang: the board answers again, a boot later (a handshake while it hangs
        # gets no answer, and the next one is tried)
        after, deadline = before, time.monotonic() + 60
        while after == before and time.monotonic() < deadline:
            with contextlib.suppress(DeviceError):
                after, _, _ = _info(board.path, timeout_s=1.0)
    finally:
        _, err = board.stop()
    assert after == (before + 1) & 0xFFFFFFFF, (before, after)
    assert "the CPU hangs at 3.0" in err and board.stats()["resets"] == ["watchdog"], err


def test_a_power_cycle_keeps_the_flash_and_draws_a_new_boot_id(build: tuple[Path, Path], tmp_path: Path) -> None:
    image, models = build
    flash = tmp_path / "board.flash"
    board = EmuBoard.start(image, models, tmp_path, flash=flash)
    try:
        record = write_record(tmp_path / "tuned.json", TUNED)
        proc = hilstation("push", "--port", board.path, "--any-board", str(record), "--save", cwd=tmp_path)
        assert proc.returncode == 0, proc.stdout + proc.stderr
        first, _, _ = _info(board.path)
    finally:
        board.stop()
    board = EmuBoard.start(image, models, tmp_path, flash=flash, name="emu2")  # unplugged and plugged in again
    try:
        second, _, _ = _info(board.path)
        proc = hilstation("probe", "--port", board.path, cwd=tmp_path)
    finally:
        board.stop()
    assert second not in (first, first + 1), (first, second)  # RAM lost: not the count a reset keeps
    assert re.search(r"cf_b\s+0\.99\b", proc.stdout), proc.stdout
    assert re.search(r"accel_median_len\s+3 samples", proc.stdout), proc.stdout


def _image(code: bytes) -> bytes:
    """A vector table (SP, reset at 0x101, the checksum in word 7) and Thumb code at 0x100."""
    words = [0x10008000, 0x101, 0, 0, 0, 0, 0]
    words.append((-sum(words)) & 0xFFFFFFFF)
    table = struct.pack("<8I", *words)
    return table + b"\x00" * (0x100 - len(table)) + code


@pytest.mark.parametrize(
    ("address", "message", "where"),
    [
        # U0ICR (IrDA), RSID: in a modelled block, not modelled; placed in the block of instructions that ran
        # it, bytes 0x100 (ldr r0) to 0x105 (b .)
        (0x4000C020, "read of an unmodelled UART0 register at 0x4000C020", "(PC in 0x00000100-0x00000105"),
        (0x400FC180, "read of an unmodelled SYSCON register at 0x400FC180", "(PC in 0x00000100-0x00000105"),
        (0x40010000, "access to an unmapped address at 0x40010000", "(PC 0x00000102)"),  # UART1: the exact PC
    ],
)
def test_a_register_outside_the_models_stops_the_run_with_its_address_and_pc(
    build: tuple[Path, Path], tmp_path: Path, address: int, message: str, where: str
) -> None:
    _, models = build
    # ldr r0, [pc, #4]; ldr r1, [r0]; b . ; (pad) ; .word address
    code = struct.pack("<HHHHI", 0x4801, 0x6801, 0xE7FE, 0, address)
    path = tmp_path / "probe.bin"
    path.write_bytes(_image(code))
    proc = hilstation("emu", str(path), "--models", str(models), "--flash", "none", "--speed", "max", "--for", "1s")
    assert proc.returncode == 3, proc.stdout + proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith("hilstation: error: ") and message in line and where in line, line
    assert "Traceback" not in proc.stderr


def test_an_image_without_the_boot_roms_checksum_is_refused(build: tuple[Path, Path], tmp_path: Path) -> None:
    image, models = build
    broken = bytearray(image.read_bytes())
    broken[28:32] = b"\x00\x00\x00\x00"  # word 7
    path = tmp_path / "broken.bin"
    path.write_bytes(bytes(broken))
    proc = hilstation("emu", str(path), "--models", str(models), "--flash", "none", "--for", "1s")
    assert proc.returncode == 3 and "checksum" in proc.stderr and "ISP mode" in proc.stderr, proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr


def test_power_cycles_in_a_run_boot_the_board_again_with_its_flash(build: tuple[Path, Path], tmp_path: Path) -> None:
    image, models = build
    stats = tmp_path / "stats.json"
    cmd = ["emu", str(image), "--models", str(models), "--flash", str(tmp_path / "f.flash"), "--speed", "max"]
    cmd += ["--fault", "power-cycle-at-s=2", "--fault", "power-cycle-at-s=3", "--for", "4s", "--stats-json", str(stats)]
    proc = hilstation(*cmd)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(stats.read_text())
    assert s["resets"] == ["power-on", "power-on"] and s["boots"] == 3, s
    # every boot samples at 100 Hz from 0.3 s on: three boots in 4 s
    assert 0.9 * (4 - 3 * 0.3) * 100 <= s["samples_read"] <= 4 * 100, s
