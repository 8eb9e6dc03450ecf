"""The firmware's ARM binary in the loop: the core built for a Cortex-M3 and run by QEMU (mps2-an385), its
UART on a pty, its sensor samples `hilstation sensor-feed` records. The host tools run against it unchanged.

Also measured here, on the same binary: the instructions each 10 ms sample period costs (QEMU -icount
shift=0 runs one instruction per emulated nanosecond), the deepest the stack went, flash and RAM.
"""

from __future__ import annotations

import json
import re
import statistics
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from hilstation.bench.conform import rule_names, run_conformance
from hilstation.device import DeviceSession
from hilstation.device.params import read_values
from hilstation.filters.board import params_from_board
from hilstation.filters.chain import run_chain
from hilstation.log.reader import load_capture
from hilstation.protocol import PARAM_SPECS, PARAMS_BY_NAME, to_bits
from hilstation.protocol.messages import (
    ParamSet,
    ParamSetResult,
    ResultCode,
    Status,
    StatusRequest,
    StreamStart,
)
from hilstation.sim.identity import ACCEL_LSB_PER_G, GYRO_LSB_PER_DPS
from tests.conftest import SUMMARY, hilstation
from tests.fw.device import (
    HANDSHAKE_S,
    START_S,
    StreamLog,
    assert_paced_across_a_divider_change,
    make,
    wait_until_ready,
)
from tests.fw.qemu import Load, QemuBoard, build_mps2
from tests.loop.conftest import TUNED, write_record

# one worker builds the image and the feed once and runs the boards one after another
pytestmark = [pytest.mark.hardware_emulation, pytest.mark.xdist_group("qemu")]

RECORD = np.dtype([("gyro", "<i2", (3,)), ("accel", "<i2", (3,)), ("temp", "<i2")])
CCLK_HZ = 96e6  # the mbed LPC1768's core clock
PERIOD_S = 0.01


@pytest.fixture(scope="module")
def elf(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return build_mps2(tmp_path_factory.mktemp("mps2-build"))


@pytest.fixture(scope="module")
def feed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("feed") / "paper-5m.bin"
    proc = hilstation("sensor-feed", str(path), "--profile", "paper", "--seed", "7", "--duration", "5m")
    assert proc.returncode == 0, proc.stderr
    return path


@pytest.fixture
def board(elf: Path, feed: Path) -> Iterator[QemuBoard]:
    b = QemuBoard.start(elf, sensors=feed)
    try:
        yield b
    finally:
        b.stop()


def default_params() -> dict[int, int]:
    return {spec.id: spec.default_bits for spec in PARAM_SPECS}


def test_capture_push_save_reboot_and_verify_against_the_arm_binary(
    board: QemuBoard, feed: Path, tmp_path: Path
) -> None:
    records = np.fromfile(feed, dtype=RECORD)
    # capture: every sample of 10 s, the board's counts being the feed's records in order
    out = tmp_path / "qemu.mcap"
    proc = hilstation("capture", "--port", board.path, "--duration", "10s", "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    c = load_capture(out)
    s = c.samples
    assert c.lost_samples == 0 and len(s) >= 990, (c.lost_samples, len(s))
    assert c.device["board_name"] == "qemu-mps2-an385"
    seq = s["sample_seq"].astype(np.int64)
    assert np.array_equal(np.diff(seq), np.ones(len(seq) - 1, dtype=np.int64))
    assert np.array_equal(s["gyro_raw_lsb"], records["gyro"][seq])  # sample k read record k
    assert np.array_equal(s["accel_raw_lsb"], records["accel"][seq])
    assert np.array_equal(s["temp_raw_lsb"], records["temp"][seq])
    # its filter output against the Python chain, run from boot (record 0) with the compiled-in defaults
    params = params_from_board(
        default_params(), ts_s=PERIOD_S, gyro_lsb_per_dps=GYRO_LSB_PER_DPS, accel_lsb_per_g=ACCEL_LSB_PER_G
    )
    ref = run_chain(params, records["gyro"][: seq[-1] + 1], records["accel"][: seq[-1] + 1])
    worst = max(
        float(np.max(np.abs(s["pitch_deg"].astype(np.float64) - ref.pitch_deg[seq]))),
        float(np.max(np.abs(s["roll_deg"].astype(np.float64) - ref.roll_deg[seq]))),
    )
    assert worst < 1e-3

    # push with save and reboot: the values come back from the emulated flash after the reset
    record = write_record(tmp_path / "tuned.json", TUNED)
    proc = hilstation("push", "--port", board.path, "--any-board", str(record), "--save", "--reboot", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert f"read back bit for bit: all {len(PARAM_SPECS)} parameters as expected" in proc.stdout
    assert (
        re.search(r"saved to flash slot", proc.stdout)
        and f"read back after reboot: all {len(PARAM_SPECS)}" in proc.stdout
    )

    # verify: the board's own chain, with the pushed values, against the host's
    proc = hilstation("verify", "--port", board.path, "--duration", "5s", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    r = json.loads(proc.stdout)
    assert r["passed"] and r["compared"] >= 450
    assert r["parameters"]["cf_b"] == pytest.approx(0.99) and r["parameters"]["accel_median_len"] == 3
    SUMMARY.append(
        f"ARM binary in QEMU (mps2-an385): capture of {len(s)} samples, 0 lost, counts = the feed's records, "
        f"pitch/roll vs the Python chain within {worst:.1e} deg; push --save --reboot read back all "
        f"{len(PARAM_SPECS)}; verify "
        f"{r['compared']} samples within {max(r['max_pitch_err_deg'], r['max_roll_err_deg']):.1e} deg"
    )


def _per_period(loads: list[Load]) -> tuple[float, float, int]:
    """Median over the load lines of instructions per period (all busy, core only), and the busiest period."""
    busy = statistics.median(x.busy_insn / x.periods for x in loads)
    core = statistics.median(x.core_insn / x.periods for x in loads)
    return busy, core, max(x.max_period_insn for x in loads)


def test_instruction_budget_of_a_sample_period(elf: Path, feed: Path, tmp_path: Path) -> None:
    board = QemuBoard.start(elf, sensors=feed, load=True, icount=True)
    try:
        idle = board.wait_loads(lambda ls: sum(not x.streaming for x in ls) >= 3, 60.0, "3 load lines, stream off")
        with DeviceSession(board.path, handshake_timeout_s=HANDSHAKE_S) as session:
            session.request(StreamStart(streams=1))
            n = len(board.loads())
            # the first line after the start mixes both; the next five are 500 periods streaming
            loads = board.wait_loads(lambda ls: sum(x.streaming for x in ls[n + 1 :]) >= 5, 60.0, "5 streaming lines")
    finally:
        board.stop()
    streaming = [x for x in loads[n + 1 :] if x.streaming]
    quiet = [x for x in idle if not x.streaming][1:]  # the first holds the boot
    busy, core, worst = _per_period(streaming)
    busy_off, _, _ = _per_period(quiet)
    stack = max(x.stack_bytes for x in loads)
    # the budget, with room: at one cycle per instruction this is 5% of the LPC1768's 96 MHz
    assert busy < 0.05 * CCLK_HZ * PERIOD_S, busy
    assert core < busy and busy_off < busy
    assert stack < 4096
    load_pct = [100 * busy * cpi / (CCLK_HZ * PERIOD_S) for cpi in (1.0, 1.5)]
    SUMMARY.append(
        f"ARM binary in QEMU, -icount shift=0: a 10 ms period streaming costs {busy:,.0f} instructions (median of "
        f"{len(streaming)} x 100 periods; {core:,.0f} in the core, the rest the UART interrupts; busiest period "
        f"{worst:,} incl. STATUS), stream off {busy_off:,.0f}; at 96 MHz that is {load_pct[0]:.2f}-{load_pct[1]:.2f}% "
        f"of the CPU (1-1.5 cycles per instruction; the drivers read register models, the I2C wire time is not in it); "
        f"deepest stack {stack} B"
    )


def test_the_timer_paces_sampling_at_the_parameters_rate(board: QemuBoard) -> None:
    log = StreamLog()
    with DeviceSession(board.path, on_stream=log, handshake_timeout_s=HANDSHAKE_S) as s:
        s.request(StreamStart(streams=1))
        log.wait_samples(200)
        spec = PARAMS_BY_NAME["sample_rate_divider"]
        r = s.request(ParamSet(param_id=spec.id, param_type=spec.type, value_bits=to_bits(spec.type, 5)))
        assert isinstance(r, ParamSetResult) and r.result == ResultCode.OK
        log.wait(lambda lg: sum(x.param_generation == 1 for x in lg.samples) >= 400, 30.0, "400 samples at 200 Hz")
        samples = list(log.samples)
    assert_paced_across_a_divider_change(samples)


def test_a_hung_main_loop_is_reset_by_the_watchdog_and_the_board_answers_again(elf: Path) -> None:
    """The proof is in device facts, not in wall time: the boot that hung names its boot id, and the board that
    answers after the watchdog's line is the very next boot (cm3_boot_id.c counts on across a reset that keeps
    RAM). No session is opened before the hang: on a loaded machine it could come after it, or straddle it
    (QemuBoard.start has seen the board answer)."""
    board = QemuBoard.start(elf, hang_at_s=2)
    try:
        line = board.wait_line(lambda x: "main loop hangs" in x, 30.0, "the hang")
        hung_match = re.search(r"boot_id (\d+)$", line)
        assert hung_match, line
        hung = int(hung_match.group(1))
        board.wait_line(
            lambda x: x == "hs_fw_mps2: watchdog reset", 30.0, "the watchdog's reset", start=board.lines.index(line)
        )
        wait_until_ready(board.path, START_S)  # it boots again and answers
        with DeviceSession(board.path, handshake_timeout_s=HANDSHAKE_S) as s:
            after = s.info.boot_id
            status = s.request(StatusRequest())
    finally:
        board.stop()
    assert after == ((hung + 1) % 2**32 or 1), (hung, after)  # the next boot (0 is never an id)
    assert isinstance(status, Status)  # and it executes requests again


def test_an_exported_header_is_what_the_arm_binary_boots_with(tmp_path: Path) -> None:
    record = write_record(tmp_path / "tuned.json", TUNED)
    header = tmp_path / "hs_defaults.h"
    assert hilstation("export", str(record), "--format", "c-header", "-o", str(header)).returncode == 0
    make(tmp_path / "build", "qemu-elf", FW_DEFAULTS=str(header))
    board = QemuBoard.start(tmp_path / "build" / "fwarm" / "hs_fw_mps2.elf")  # blank flash: the defaults run
    try:
        with DeviceSession(board.path, handshake_timeout_s=HANDSHAKE_S) as s:
            values = read_values(s)
    finally:
        board.stop()
    for name, value in TUNED.items():
        spec = PARAMS_BY_NAME[name]
        assert values.bits[spec.id] == to_bits(spec.type, value), name  # type: ignore[arg-type]


def test_lpc1768_image_for_the_mbed_drive(tmp_path: Path) -> None:
    out = make(tmp_path, "lpc1768-bin")
    image = (tmp_path / "hs_fw_lpc1768.bin").read_bytes()
    words = np.frombuffer(image[:32], dtype="<u4").astype(np.uint64)
    assert int(words.sum()) % 2**32 == 0  # the boot ROM's vector checksum
    assert words[0] == 0x10000000 + 32 * 1024 - 32  # stack top below the 32 bytes IAP uses
    assert words[1] & 1 == 1 and words[1] < 0xE000  # a Thumb reset handler inside the image
    assert len(image) < 0xE000  # below the parameter sectors
    m = re.search(r"flash (\d+) B \(text\+data\), RAM (\d+) B \(data\+bss\)", out)
    assert m, out
    # with an exported header, its values are the image's compiled-in defaults
    record = write_record(tmp_path / "tuned.json", TUNED)
    header = tmp_path / "hs_defaults.h"
    assert hilstation("export", str(record), "--format", "c-header", "-o", str(header)).returncode == 0
    make(tmp_path / "tuned", "lpc1768-bin", FW_DEFAULTS=str(header))
    tuned = (tmp_path / "tuned" / "hs_fw_lpc1768.bin").read_bytes()
    cf_b = to_bits(PARAMS_BY_NAME["cf_b"].type, TUNED["cf_b"]).to_bytes(4, "little")
    assert cf_b in tuned and cf_b not in image
    SUMMARY.append(f"make lpc1768-bin: {len(image):,} B image, flash {int(m.group(1)):,} B, RAM {int(m.group(2)):,} B")


def test_the_arm_binary_keeps_the_protocol(board: QemuBoard) -> None:
    """`protocol conform` on the Cortex-M3 image, but for the two rules that only wait (txn-timeout, 14 s, and
    status-stream, 3 s, pass on hs_fw_host, the same core): its boot id survives the reset in .noinit RAM."""
    slow = {"txn-timeout", "status-stream"}
    report = run_conformance(board.path, only=tuple(n for n in rule_names() if n not in slow))
    failed = [f"{o.rule.name}: {o.detail}" for o in report.outcomes if not o.passed]
    assert not failed
    assert report.restored.startswith("parameters put back as found and saved")
    reboot = next(o for o in report.outcomes if o.rule.name == "reboot")
    SUMMARY.append(f"ARM binary in QEMU: protocol conform {len(report.outcomes)} of {len(report.outcomes)} rules hold")
    assert "no reply from the old boot" in reboot.detail
