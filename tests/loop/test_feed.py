"""`hilstation sensor-feed`: the records the C device reads, from the models or from a capture."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np

from hilstation.log.reader import load_capture
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator
from tests.conftest import hilstation
from tests.helpers import decode_records
from tests.sample_logs import MPU_10MIN


def test_model_records_are_the_simulators_counts(tmp_path: Path) -> None:
    out = tmp_path / "feed.bin"
    proc = hilstation("sensor-feed", str(out), "--seed", "4", "--duration", "30s")
    assert proc.returncode == 0, proc.stderr
    rows = decode_records(out.read_bytes())
    block = SensorSimulator(load_profile("paper"), seed=4).next_block(3000)
    assert rows.size == 3000
    assert np.array_equal(rows["gyro"], block.gyro_raw_lsb) and np.array_equal(rows["accel"], block.accel_raw_lsb)
    assert np.array_equal(rows["temp"], block.temp_raw_lsb)
    streamed = subprocess.run(
        [sys.executable, "-m", "hilstation", "sensor-feed", "-", "--seed", "4", "--duration", "30s"],
        capture_output=True,
        timeout=120,
        check=True,
    ).stdout
    assert streamed == out.read_bytes()


def test_a_capture_of_another_sensor_is_converted_to_reference_counts(tmp_path: Path) -> None:
    cap = MPU_10MIN
    out = tmp_path / "mpu.bin"
    proc = hilstation("sensor-feed", str(out), "--capture", str(cap))
    assert proc.returncode == 0, proc.stderr
    assert "converted to the reference board's 14.375 and 256" in proc.stderr
    rows = decode_records(out.read_bytes())
    c = load_capture(cap)
    assert rows.size == c.samples.size
    assert np.array_equal(rows["gyro"], np.round(c.gyro_dps * 14.375).astype(np.int16))
    assert np.array_equal(rows["accel"], np.round(c.accel_g * 256).astype(np.int16))
    assert abs(float(np.mean(rows["accel"][:, 2])) / 256 - float(np.mean(c.accel_g[:, 2]))) < 1e-3
