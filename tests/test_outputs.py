"""`-` as an output means standard output, everywhere a text can go there; elsewhere it is refused in one line.

Either way no file named "-" appears: that was `hilstation export ... -o -`.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.conftest import ROOT, hilstation
from tests.sample_logs import MPU_10MIN, PAPER_10MIN

RECORD = ROOT / "tests" / "loop" / "golden" / "tuned-record.json"


@pytest.mark.parametrize("args", [("-o", "-"), ("--output", "-"), ()])
def test_export_to_stdout(tmp_path: Path, args: tuple[str, ...]) -> None:
    proc = hilstation("export", str(RECORD), "--format", "c-header", *args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == (ROOT / "tests" / "loop" / "golden" / "tuned.h").read_text()
    assert proc.stderr == "" and list(tmp_path.iterdir()) == []


def test_calibrate_record_to_stdout_with_the_report_on_stderr(tmp_path: Path) -> None:
    proc = hilstation("calibrate", str(PAPER_10MIN), "--out", "-", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)  # stdout holds the record alone
    assert record["format"] == "hilstation.calibration" and "stationary" in record
    assert "stationary: 600.0 s used" in proc.stderr
    assert list(tmp_path.iterdir()) == []  # not calibration/<uid>.json either


def test_calibrate_kalibr_to_stdout(tmp_path: Path) -> None:
    proc = hilstation("calibrate", str(PAPER_10MIN), "--out", "r.json", "--kalibr", "-", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("#") or "gyroscope_noise_density" in proc.stdout
    assert "accelerometer_noise_density" in proc.stdout and "gyroscope_random_walk" in proc.stdout
    assert "record written to r.json" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("calibrate", str(PAPER_10MIN), "--json", "--kalibr", "-"), "--json and --kalibr - would both write"),
        (("calibrate", str(PAPER_10MIN), "--out", "-", "--kalibr", "-"), "--out - and --kalibr - would both write"),
        (("calibrate", str(PAPER_10MIN), "--plot", "-"), "--plot -: the figures are PNG files in a directory"),
        (("capture", "--port", "sim://?speed=max&flash=none", "--duration", "1s", "--out", "-"), "--out -: a capture"),
        (("import", "x.csv", "--preset", "mpu6050", "--out", "-"), "--out -: a capture is a file"),
        (("tune", str(MPU_10MIN), "--record", "-"), "--record -: tune updates the calibration record in place"),
        (("tune", str(MPU_10MIN), "--plot", "-"), "--plot -: the trade-off figure is a PNG file"),
        (("sim", "--link", "-"), "--link -: the link is a symlink"),
        (("tui", "--captures", "-"), "--captures -: recordings go into a directory"),
    ],
)
def test_a_file_that_must_be_a_file_refuses_stdout(tmp_path: Path, args: tuple[str, ...], message: str) -> None:
    proc = hilstation(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and proc.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []  # nothing written, no file named "-"


def test_sim_stats_to_stdout(tmp_path: Path) -> None:
    proc = hilstation("sim", "--speed", "max", "--flash", "none", "--for", "1s", "--stats-json", "-", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    first, rest = proc.stdout.split("\n", 1)
    assert " board on /dev/pts/" in first
    assert json.loads(rest)["link"]["bytes_from_host"] == 0
    assert list(tmp_path.iterdir()) == []
