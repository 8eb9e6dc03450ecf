"""Progress on the commands that take more than a second: on a terminal a redrawn line on stderr, in a
pipe nothing unless --progress asks for it (then a line a second at most)."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import hilstation
from tests.sample_logs import MPU_10MIN, PAPER_10MIN


def commands(tmp: Path) -> dict[str, list[str]]:
    return {
        "calibrate": ["calibrate", str(PAPER_10MIN), "--out", str(tmp / "rec.json")],
        "tune": ["tune", str(PAPER_10MIN), "--record", str(tmp / "tuned.json")],
        "convert": ["convert", str(MPU_10MIN), "--to", "parquet", "-o", str(tmp / "out.parquet"), "--force"],
        "import": ["import", str(tmp / "bag"), "--preset", "mpu6050", "--out", str(tmp / "back.mcap"), "--force"],
    }


@pytest.fixture(scope="module")
def tmp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("progress")
    assert hilstation("convert", str(MPU_10MIN), "--to", "ros2", "-o", str(path / "bag")).returncode == 0
    return path


@pytest.mark.slow
@pytest.mark.parametrize("command", ["calibrate", "tune", "convert", "import"])
def test_piped_progress_only_when_asked(command: str, tmp: Path) -> None:
    args = commands(tmp)[command]
    quiet = hilstation(*args)
    assert quiet.returncode == 0, quiet.stderr
    assert f"{command}:" not in quiet.stderr
    loud = hilstation(*args, "--progress")
    assert loud.returncode == 0, loud.stderr
    lines = [line for line in loud.stderr.splitlines() if line.startswith(f"{command}:")]
    assert lines[0].startswith(f"{command}:   0%") and lines[-1].startswith(f"{command}: 100%"), loud.stderr
    assert "\r" not in loud.stderr  # a log gets lines, not redraws


def test_a_terminal_gets_one_redrawn_line(tmp: Path) -> None:
    controller, terminal = pty.openpty()
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "hilstation", *commands(tmp)["convert"]],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=terminal,
            timeout=300,
            check=False,
        )
        os.close(terminal)
        terminal = -1
        out = b""
        while True:
            try:
                chunk = os.read(controller, 65536)
            except OSError:  # the terminal's other end is closed: all read
                break
            if not chunk:
                break
            out += chunk
    finally:
        if terminal >= 0:
            os.close(terminal)
        os.close(controller)
    assert proc.returncode == 0
    text = out.decode()
    assert "\rconvert:   0%" in text and "\rconvert: 100%" in text
    assert text.rstrip().splitlines()[-1].endswith("calibration not applied)")  # the redrawn line is cleared first
