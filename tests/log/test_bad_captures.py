"""Bad captures through every command that loads one (issue 14): one line, exit 2, no traceback.

The loader checks the layout before it indexes: a /imu/sample message of another length than the layout's
44-byte sample used to be read 44 bytes on into the next record (garbage samples, or an IndexError), and a
device record without its scales gave a KeyError in tune. A hypothesis fuzz damages a small capture's bytes
and loads it: a Capture or a CaptureFormatError, never anything else.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hilstation.cli.main import main
from hilstation.log import layout
from hilstation.log.reader import CaptureFormatError, load_capture
from hilstation.log.writer import CaptureWriter
from tests.log.test_reader import write_capture

SCALES = {"gyro_lsb_per_dps": 14.375, "accel_lsb_per_g": 256.0, "temp_lsb_per_degc": 280.0, "sample_period_us": 10000}


def odd_capture(path: Path, payload_bytes: int, device: dict[str, Any], n: int = 3500) -> Path:
    with CaptureWriter(path) as w:
        w.metadata(layout.META_CAPTURE, {"format_version": "1", "label": "odd"})
        w.metadata(layout.META_DEVICE, device)
        for i in range(n):
            w.sample(
                bytes([i % 251]) * payload_bytes,
                host_time_ns=1_700_000_000 * 10**9 + i * 10**7,
                device_time_us=i * 10_000,
                seq=i,
            )
    return path


def commands(capture: Path, tmp: Path) -> dict[str, list[str]]:
    return {
        "info": ["info", str(capture)],
        "calibrate": ["calibrate", str(capture), "--out", str(tmp / "record.json")],
        "tune": ["tune", str(capture), "--record", str(tmp / "record.json")],
        "sensor-feed": ["sensor-feed", str(tmp / "feed.bin"), "--capture", str(capture)],
    }


@pytest.mark.parametrize("command", ["info", "calibrate", "tune", "sensor-feed"])
@pytest.mark.parametrize("payload_bytes", [0, 4, 20, 43, 45])
def test_samples_not_of_the_layout_are_refused_by_every_command(
    payload_bytes: int, command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    capture = odd_capture(tmp_path / "odd.mcap", payload_bytes, SCALES)
    code = main(commands(capture, tmp_path)[command])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert f"3500 {layout.SAMPLE_TOPIC} messages are not the layout's 44-byte sample" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["odd.mcap"]  # nothing written


@pytest.mark.parametrize(
    ("device", "message"),
    [
        ({k: v for k, v in SCALES.items() if k != "gyro_lsb_per_dps"}, "has no gyro_lsb_per_dps"),
        (SCALES | {"accel_lsb_per_g": 0}, "accel_lsb_per_g is 0, not a number above 0"),
        (SCALES | {"gyro_lsb_per_dps": "fast"}, "has no gyro_lsb_per_dps"),
        (SCALES | {"sample_period_us": 0}, "sample_period_us is 0, not above 0"),
    ],
)
@pytest.mark.parametrize("command", ["calibrate", "tune"])
def test_a_device_record_without_its_scales_is_one_line(
    device: dict[str, Any], message: str, command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    capture = odd_capture(tmp_path / "noscale.mcap", layout.SAMPLE_BYTES, device)
    code = main(commands(capture, tmp_path)[command])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["noscale.mcap"]


@pytest.fixture(scope="module")
def small_capture(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("cap") / "c.mcap"
    write_capture(path, 600)
    return path.read_bytes()


def _damaged(data: st.DataObject, capture: bytes) -> bytes:
    """capture with 1 to 8 bit flips, cuts of up to 64 bytes or inserts of up to 16 random bytes."""
    raw = bytearray(capture)
    for _ in range(data.draw(st.integers(1, 8))):
        at = data.draw(st.integers(0, len(raw) - 1))
        kind = data.draw(st.sampled_from(["flip", "cut", "insert"]))
        if kind == "flip":
            raw[at] ^= 1 << data.draw(st.integers(0, 7))
        elif kind == "cut":
            del raw[at : at + data.draw(st.integers(1, 64))]
        else:
            raw[at:at] = data.draw(st.binary(min_size=1, max_size=16))
        if not raw:
            raw = bytearray(b"\x00")
    return bytes(raw)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_damaged_captures_load_or_are_refused(
    data: st.DataObject, small_capture: bytes, tmp_path_factory: pytest.TempPathFactory
) -> None:
    path = tmp_path_factory.mktemp("fuzz") / "c.mcap"
    path.write_bytes(_damaged(data, small_capture))
    try:
        c = load_capture(path)
    except CaptureFormatError:
        return
    assert c.samples.dtype == layout.SAMPLE_DTYPE and c.host_time_ns.size == c.samples.size


@pytest.mark.parametrize("command", ["info", "calibrate", "tune", "sensor-feed"])
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_damaged_captures_through_every_command_give_one_line_or_a_result(
    command: str,
    data: st.DataObject,
    small_capture: bytes,
    tmp_path_factory: pytest.TempPathFactory,
    capsys: pytest.CaptureFixture[str],
) -> None:
    # every command that reads a capture, on the damage above: it works on what is left, or says why not in
    # one line with exit 2 (not a capture) or 3 (damaged: what was skipped) and writes nothing (a 6 s capture
    # is too short to calibrate or tune: refused)
    raw = _damaged(data, small_capture)
    tmp = tmp_path_factory.mktemp("fuzz")
    path = tmp / "c.mcap"
    path.write_bytes(raw)
    capsys.readouterr()
    code = main(commands(path, tmp)[command])
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    if code == 0:
        return
    assert code in (2, 3) and err.count("\n") == 1 and err.startswith("hilstation: error:"), (code, err)
    assert code == 2 or (("skipped" in err or "fails its CRC" in err) and "--allow-damaged" in err), err  # 3: damaged
    assert sorted(p.name for p in tmp.iterdir()) == ["c.mcap"] and path.read_bytes() == raw


GOOD_CSV = "t,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n" + "".join(
    f"{i / 100},{i % 5},0,-1,3,0,{1000 + i % 3}\n" for i in range(50)
)


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (["--rate", "0"], "--rate 0 Hz is not a sample rate"),
        (["--rate", "-5"], "--rate -5 Hz is not a sample rate"),
        (["--rate", "nan"], "--rate nan Hz is not a sample rate"),
        (["--rate", "inf"], "--rate inf Hz is not a sample rate"),
        (["--rate", "1e9"], "gives a period of 0.001 us"),
        (["--rate", "1e-4"], "gives a period of 1e+10 us"),
        (["--gyro-lsb-per-dps", "0"], "--gyro-lsb-per-dps 0 is not a scale above 0"),
        (["--gyro-lsb-per-dps", "-1"], "--gyro-lsb-per-dps -1 is not a scale above 0"),
        (["--accel-lsb-per-g", "nan"], "--accel-lsb-per-g nan is not a scale above 0"),
        (["--temp-offset-degc", "inf"], "--temp-offset-degc inf is not a finite number"),
    ],
)
def test_import_refuses_a_rate_or_scale_no_capture_can_hold(
    flags: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "in.csv"
    src.write_text(GOOD_CSV)
    code = main(["import", str(src), "--preset", "mpu6050", "--out", str(tmp_path / "x.mcap"), *flags])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "x.mcap").exists()


CELLS = st.sampled_from(["0", "1", "-3", "1.5", "", "x", "nan", "inf", "1e400", "9" * 30, " 2", "\x00", "é"])


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    rows=st.lists(st.lists(CELLS, min_size=0, max_size=9), min_size=0, max_size=6),
    header=st.sampled_from(
        ["t,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z", "gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z", "a,b", ""]
    ),
)
def test_generated_bad_csvs_are_imported_or_refused_in_one_line(
    rows: list[list[str]], header: str, tmp_path_factory: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]
) -> None:
    tmp = tmp_path_factory.mktemp("csv")
    src = tmp / "in.csv"
    src.write_text(header + "\n" + "".join(",".join(r) + "\n" for r in rows), encoding="utf-8")
    out = tmp / "x.mcap"
    code = main(["import", str(src), "--preset", "mpu6050", "--out", str(out)])
    err = capsys.readouterr().err
    if code == 0:
        assert load_capture(out).samples.size == sum(1 for r in rows if r)
        return
    assert code == 2 and err.count("\n") == 1 and err.startswith("hilstation: error:"), err
    assert not out.exists()
