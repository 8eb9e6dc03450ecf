"""Damaged captures (issue 31, points 1, 3, 19, 20): never a quiet wrong answer.

Every command that reads a capture's samples says what it skipped (a damaged chunk, a malformed record, a
record torn at the end, a data section that fails its CRC) and exits 3 unless --allow-damaged accepts the
loss; `info` checks every chunk's CRC and the data and summary sections' CRCs, so a flipped bit never reads
"complete, 0 lost". A FIFO or a directory is refused in one line instead of blocking. The hypothesis test at
the end flips bits in a small capture and runs every sample-reading command on it: each gives the original's
samples or says, exiting non-zero, how much it skipped.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hilstation.bench.report import ReportRequest, gather
from hilstation.bench.view import load_view
from hilstation.cli.main import main
from hilstation.errors import HilstationError
from hilstation.log.reader import CaptureFormatError, DamagedCaptureError, load_capture, verify_capture
from hilstation.log.summary import capture_info, summarise
from tests.conftest import hilstation
from tests.log.damaged_helpers import CHUNK_SAMPLES, flip_in_chunk, records, small_capture
from tests.sample_logs import PAPER_FAULTS

N = 4000


@pytest.fixture(scope="module")
def original(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return small_capture(tmp_path_factory.mktemp("orig") / "c.mcap", N)


def run(*args: str) -> tuple[int, str, str]:
    """The CLI in this process: (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def damaged_copy(original: Path, tmp: Path, data: bytes | None = None) -> Path:
    path = tmp / "c.mcap"
    path.write_bytes(flip_in_chunk(original.read_bytes(), 2) if data is None else data)
    return path


# -- point 1: info tells a damaged file ------------------------------------------------------------------


def test_info_tells_a_flipped_bit_in_a_chunk_and_exits_3_unless_allowed(original: Path, tmp_path: Path) -> None:
    path = damaged_copy(original, tmp_path)
    info = capture_info(path)
    assert info["damage"]["damaged_chunks"] == 1 and info["samples"] == N - CHUNK_SAMPLES
    assert info["skipped"] == f"1 damaged chunk(s) skipped; {N - CHUNK_SAMPLES} samples read from 7 chunk(s)"
    proc = hilstation("info", str(path))  # the real CLI
    assert proc.returncode == 3, proc.stderr
    assert f"DAMAGED: 1 damaged chunk(s) skipped; {N - CHUNK_SAMPLES} samples read" in proc.stdout
    assert f"{N - CHUNK_SAMPLES} samples at" in proc.stdout and "ended: complete (when it was recorded" in proc.stdout
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("hilstation: error: ")
    allowed = hilstation("info", str(path), "--allow-damaged", "--json")
    assert allowed.returncode == 0 and json.loads(allowed.stdout)["damage"]["damaged_chunks"] == 1
    intact = hilstation("info", str(original))
    assert intact.returncode == 0 and "DAMAGED" not in intact.stdout and f"{N} samples" in intact.stdout
    out = tmp_path / "out.csv"
    converted = hilstation("convert", str(path), "--to", "csv", "-o", str(out))  # before: 3,500 rows, exit 0
    assert converted.returncode == 3 and "1 damaged chunk(s) skipped" in converted.stderr and not out.exists()


def test_info_tells_a_metadata_record_damaged_outside_every_chunk(original: Path, tmp_path: Path) -> None:
    # the device record's gyro scale, one bit: no chunk CRC covers it, the data section's CRC does
    raw = bytearray(original.read_bytes())
    at = raw.index(b"14.375")
    raw[at + 3] ^= 0x01  # 14.375 -> 14.275: every rate in deg/s 0.7% off
    path = damaged_copy(original, tmp_path, bytes(raw))
    assert verify_capture(path).data_crc_failed
    code, _out, err = run("info", str(path))
    assert code == 3 and "fails its CRC outside the chunks" in err
    for command in (["convert", str(path), "--to", "csv", "-o", str(tmp_path / "o.csv")], ["calibrate", str(path)]):
        code, _out, err = run(*command)
        assert code == 3 and "fails its CRC outside the chunks" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.mcap"]


@pytest.mark.parametrize("name", ["mpu6050-rotate-x-up.mcap", "xsens-multipos.mcap"])
def test_an_imported_captures_metadata_is_covered_by_the_data_crc_too(name: str, tmp_path: Path) -> None:
    """Imports carry the data section's CRC as captures do: a digit of an imported board's scale changed in the
    file (no chunk CRC covers the metadata) is told, not converted into values off by the change."""
    from tests.sample_logs import SAMPLE_LOGS

    raw = bytearray((SAMPLE_LOGS / name).read_bytes())
    at = raw.index(b'"accel_lsb_per_g"') if b'"accel_lsb_per_g"' in raw else raw.index(b"accel_lsb_per_g")
    digit = next(i for i in range(at, at + 64) if chr(raw[i]).isdigit())
    raw[digit] = ord("9") if raw[digit] != ord("9") else ord("8")
    path = tmp_path / name
    path.write_bytes(bytes(raw))
    assert verify_capture(path).data_crc_failed
    code, _out, err = run("convert", str(path), "--to", "csv", "-o", str(tmp_path / "o.csv"))
    assert code == 3 and "fails its CRC outside the chunks" in err, err
    assert not (tmp_path / "o.csv").exists()


def _statistics_offset(data: bytes) -> int:
    """Where the summary's Statistics record starts (the footer's summary offsets lead to it)."""
    footer = len(data) - 8 - 29
    _start, offsets, _crc = struct.unpack_from("<QQI", data, footer + 9)
    pos = offsets
    while pos < footer:
        _op, length = struct.unpack_from("<BQ", data, pos)
        group, start, _len = struct.unpack_from("<BQQ", data, pos + 9)
        if group == 0x0B:
            return int(start)
        pos += 9 + length
    raise AssertionError("no statistics")


def test_info_checks_the_summary_against_its_crc_and_the_chunks(original: Path, tmp_path: Path) -> None:
    raw = bytearray(original.read_bytes())
    raw[_statistics_offset(bytes(raw)) + 9] ^= 0x40  # the message count, 64 more
    path = damaged_copy(original, tmp_path, bytes(raw))
    info = capture_info(path)
    assert info["samples"] == N and "the summary section fails its CRC" in info["truncated"]


def test_a_record_torn_at_the_end_is_damage_and_a_cut_between_records_is_not(original: Path, tmp_path: Path) -> None:
    data = original.read_bytes()
    chunks = [(pos, length) for op, pos, length in records(data) if op == 0x06]
    pos, length = chunks[3]
    torn = damaged_copy(original, tmp_path, data[: pos + 9 + length // 2])  # a write that failed mid-chunk
    d = load_capture(torn).damage
    assert d.torn_tail_bytes == 9 + length // 2 and d.skipped and not d.finished
    assert d.samples_read == 3 * CHUNK_SAMPLES
    code, _out, err = run("convert", str(torn), "--to", "csv", "-o", str(tmp_path / "o.csv"))
    assert code == 3 and f"the file's last {9 + length // 2} bytes" in err
    # killed between two chunks (the capture writes a chunk at a time): nothing lost but the index
    clean = damaged_copy(original, tmp_path, data[:pos])
    c = load_capture(clean)
    assert not c.damage.skipped and not c.damage.finished and c.truncated and "did not finish" in c.truncated
    code, out, _err = run("info", str(clean))
    assert code == 0 and "NOTE: the file ends" in out


@pytest.mark.parametrize(
    "command",
    [
        ["convert", "{c}", "--to", "csv", "-o", "{t}/o.csv"],
        ["convert", "{c}", "--to", "parquet", "-o", "{t}/o.parquet"],
        ["convert", "{c}", "--to", "ros1", "-o", "{t}/o.bag"],
        ["convert", "{c}", "--to", "ros2", "-o", "{t}/o_bag"],
        ["calibrate", "{c}", "--out", "{t}/r.json"],
        ["tune", "{c}", "--record", "{t}/r.json"],
        ["sensor-feed", "{t}/feed.bin", "--capture", "{c}"],
        ["report", "{record}", "--capture", "{c}", "-o", "{t}/page.html"],
        ["info", "{c}"],
    ],
    ids=lambda c: " ".join(c[:3]).replace("{c}", "").replace("{t}/", "").strip(),
)
def test_every_command_refuses_a_damaged_capture_unless_allowed(
    command: list[str], original: Path, tmp_path: Path
) -> None:
    record = tmp_path / "record.json"
    assert run("calibrate", str(original), "--out", str(record))[0] == 0
    work = tmp_path / "work"
    work.mkdir()
    path = damaged_copy(original, work)
    args = [a.format(c=path, t=work, record=record) for a in command]
    code, _out, err = run(*args)
    assert code == 3 and err.count("\n") == 1, err
    assert f"1 damaged chunk(s) skipped; {N - CHUNK_SAMPLES} samples read" in err and "--allow-damaged" in err
    assert sorted(p.name for p in work.iterdir()) == ["c.mcap"]  # nothing written
    code, _out, err = run(*args, "--allow-damaged")
    if command[0] == "tune":  # 35 s left: too short to tune, which is said after the damage was accepted
        assert code == 2 and "tuning wants at least a minute" in err
        return
    assert code == 0, err
    if command[0] != "info":
        assert f"warning: {path}: 1 damaged chunk(s) skipped" in err


def test_the_viewer_refuses_a_damaged_capture_unless_allowed(original: Path, tmp_path: Path) -> None:
    path = damaged_copy(original, tmp_path)
    with pytest.raises(DamagedCaptureError, match="1 damaged chunk"):
        load_view(path)
    view = load_view(path, allow_damaged=True)
    assert view.samples == N - CHUNK_SAMPLES and view.truncated and "1 damaged chunk" in view.truncated
    assert view.damage.damaged_chunks == 1  # what view_cmd says on stderr before the window opens


# -- point 3: a path that is not a regular file ----------------------------------------------------------


@pytest.mark.parametrize(
    "command",
    [
        ["info", "{p}"],
        ["convert", "{p}", "--to", "csv", "-o", "{t}/o.csv"],
        ["calibrate", "{p}", "--out", "{t}/r.json"],
        ["tune", "{p}", "--record", "{t}/r.json"],
        ["sensor-feed", "{t}/f.bin", "--capture", "{p}"],
    ],
    ids=lambda c: c[0],
)
@pytest.mark.parametrize("kind", ["fifo", "directory", "device"])
def test_a_fifo_a_directory_or_a_device_is_refused_in_one_line_not_waited_on(
    kind: str, command: list[str], tmp_path: Path
) -> None:
    if kind == "fifo":
        path = tmp_path / "run.mcap"
        os.mkfifo(path)  # no writer: reading it would block forever
    elif kind == "directory":
        path = tmp_path / "run.mcap"
        path.mkdir()
    else:
        path = Path("/dev/zero")  # reading it never ends
    args = [a.format(p=path, t=tmp_path) for a in command]
    proc = hilstation(*args, timeout=60)  # the real CLI: before, info, convert and calibrate never returned
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and "not a capture file" in proc.stderr, proc.stderr
    named = {"fifo": "is a FIFO", "directory": "is a directory", "device": "is not a regular file"}[kind]
    assert named in proc.stderr


def test_the_viewer_refuses_a_device_file() -> None:
    with pytest.raises(CaptureFormatError, match="/dev/zero is not a regular file"):
        load_view(Path("/dev/zero"))


# -- point 19: an outage in device time ------------------------------------------------------------------


def test_info_gives_an_accelerated_captures_outage_in_device_time() -> None:
    # paper-faults.mcap: a 5 s USB unplug at 60 s, recorded at speed=max (0.27 s of the host's wall time)
    info = capture_info(PAPER_FAULTS)
    (outage,) = info["outages"]
    assert outage["device_s"] == pytest.approx(5.01) and outage["outage_s"] < 1.0
    assert summarise(load_capture(PAPER_FAULTS))["outages"] == [outage]  # the samples' path agrees
    proc = hilstation("info", str(PAPER_FAULTS))
    # the wall time is the host's when the file was made (the machine's load then), so only its form is checked
    wall = f"{outage['outage_s']:.2f}"
    assert proc.returncode == 0 and f"outage 5.01 s of device time ({wall} s of host wall time)" in proc.stdout


def test_an_outage_the_board_restarted_in_has_no_device_time() -> None:
    from hilstation.log.capture_events import CaptureEvent, DeviceRestart, Gap, OutageEnd, OutageStart
    from hilstation.log.summary import outages_of

    events: list[CaptureEvent] = [
        OutageStart(0, "unplugged", 99),
        OutageEnd(0, "p", 2.0),
        DeviceRestart(0, 0),
        Gap(0, before_seq=300, lost=10),
    ]
    assert outages_of(events, 0.01) == [{"outage_s": 2.0, "device_s": None, "port": "p"}]
    events[2:3] = []  # no restart: the first gap after it is the outage's only when it follows seq 99
    assert outages_of(events, 0.01)[0]["device_s"] is None  # 300 - 10 - 1 != 99
    events[2] = Gap(0, before_seq=300, lost=200)
    assert outages_of(events, 0.01)[0]["device_s"] == pytest.approx(2.0)


# -- point 20: a bag given to info -----------------------------------------------------------------------


def test_info_on_a_ros_bag_points_to_import(original: Path, tmp_path: Path) -> None:
    assert run("convert", str(original), "--to", "ros1", "-o", str(tmp_path / "run.bag"))[0] == 0
    assert run("convert", str(original), "--to", "ros2", "-o", str(tmp_path / "run_bag"))[0] == 0
    (inner,) = (tmp_path / "run_bag").glob("*.mcap")
    for path, what in (
        (tmp_path / "run.bag", "is a ROS 1 bag"),
        (inner, "a ROS 2 bag"),
        (tmp_path / "run_bag", "a ROS 2 bag"),
    ):
        code, _out, err = run("info", str(path))
        assert code == 2 and err.count("\n") == 1 and what in err and "`hilstation import" in err, err


# -- the "done when": bit flips through every sample-reading command ------------------------------


def _csv_rows(path: Path) -> list[str]:
    return [line for line in path.read_text().splitlines() if not line.startswith("#")]


def _outcomes(capture: Path, tmp: Path, record: Path) -> dict[str, tuple[int, Any, str]]:
    """Each sample-reading command on capture: (exit code, what it gave of the samples, stderr). In process
    (a CLI child an example would take minutes); view and report through their workflows, as their CLIs call
    them (the viewer needs a display, the page's figures take seconds)."""
    out: dict[str, tuple[int, Any, str]] = {}
    code, stdout, err = run("info", str(capture), "--json")
    info = json.loads(stdout) if stdout else {}
    out["info"] = (code, (info.get("samples"), info.get("lost_samples")), err)
    code, _, err = run("convert", str(capture), "--to", "csv", "-o", str(tmp / "o.csv"), "--force")
    out["convert"] = (code, _csv_rows(tmp / "o.csv") if code == 0 else None, err)
    code, _, err = run("sensor-feed", str(tmp / "f.bin"), "--capture", str(capture))
    out["sensor-feed"] = (code, (tmp / "f.bin").read_bytes() if code == 0 else None, err)
    code, stdout, err = run("calibrate", str(capture), "--out", "-")
    gave = json.loads(stdout)["parameters"] if code == 0 else None  # the record alone on stdout
    out["calibrate"] = (code, gave, err)
    code, _, err = run("tune", str(capture), "--record", str(tmp / "t.json"))  # too short: refused with its count
    out["tune"] = (code, err.replace(str(capture), "C") if "tuning wants" in err else None, err)
    for name, call in (
        ("view", lambda: load_view(capture)),
        ("report", lambda: gather(ReportRequest(record, capture), np.array([1.0]))),
    ):
        try:
            result = call()
        except DamagedCaptureError as exc:
            out[name] = (3, None, str(exc))
            continue
        except HilstationError as exc:  # not a capture, too short: what the CLI prints in one line
            out[name] = (exc.exit_code, None, str(exc))
            continue
        if name == "view":
            out[name] = (0, (result.t_s.tolist(), result.gyro_dps.tolist()), "")
        else:
            out[name] = (0, (result.capture["samples"], dict(result.run.record.parameters)), "")
    return out


@pytest.fixture(scope="module", params=[True, False], ids=["with the data CRC", "without (before it, imports)"])
def expected(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[dict[str, Any], Path, Path]:
    tmp = tmp_path_factory.mktemp("expected")
    source = small_capture(tmp / "c.mcap", N, data_crc=request.param)
    record = tmp / "record.json"
    assert run("calibrate", str(source), "--out", str(record))[0] == 0
    outcomes = _outcomes(source, tmp, record)
    assert all(code == 0 for name, (code, _, _) in outcomes.items() if name != "tune"), outcomes
    return {name: gave for name, (_, gave, _) in outcomes.items()}, record, source


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_bit_flips_give_the_same_samples_or_a_non_zero_exit_saying_what_was_skipped(
    data: st.DataObject,
    expected: tuple[dict[str, Any], Path, Path],
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    gave, record, original = expected
    raw = bytearray(original.read_bytes())
    # one to four flips, each in a record drawn first (the header, a metadata record, a chunk, a message index,
    # the data end) or in the summary and footer, then anywhere in it: hypothesis draws small integers more
    # often, and a position drawn over the whole file would mostly hit the magic and the header
    walked = records(bytes(raw))
    data_end = walked[-1][1]
    has_crc = raw[data_end + 9 : data_end + 13] != b"\0\0\0\0"
    # without the data section's CRC nothing can tell a flipped digit in a metadata record (the device's
    # scales): the limit of a file written before it, or by an import (docs/log-format.md, Damaged files)
    regions = [(pos, 9 + length) for op, pos, length in walked if has_crc or op != 0x0C]
    end = data_end + 13
    regions += [(0, 8), (end, len(raw) - end)]  # the magic; the summary section and the footer
    for _ in range(data.draw(st.integers(1, 4))):
        start, size = data.draw(st.sampled_from(regions))
        raw[start + data.draw(st.integers(0, size - 1))] ^= 1 << data.draw(st.integers(0, 7))
    tmp = tmp_path_factory.mktemp("flip")
    capture = tmp / "c.mcap"
    capture.write_bytes(bytes(raw))
    for name, (code, samples, err) in _outcomes(capture, tmp, record).items():
        if code == 0 or (name == "tune" and samples is not None):
            assert samples == gave[name], (name, err)  # the same samples as the original
            continue
        assert code in (2, 3), (name, code, err)
        assert "Traceback" not in err
        if code == 3:
            assert "skipped" in err or "fails its CRC" in err, (name, err)  # what was skipped, how much was read
