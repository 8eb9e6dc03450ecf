"""The bags' orientation_covariance is that of the filter that made the orientation: the capture-time
parameters' chain as the record's tuning measured it, not the record's tuned winner; unknown (zeros, REP-145)
after a parameter change or a restart, and for a chain the record did not measure."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2
from rosbags.typesys import Stores, get_typestore

from hilstation.calib.record_format import RECORD_FORMAT
from hilstation.calib.record_model import CalibrationRecord
from hilstation.convert.orientation import Chain, chain_of, evaluated_chains, made_by_start_chain
from hilstation.log import layout
from hilstation.log.reader import load_capture
from tests.conftest import hilstation
from tests.sample_logs import PAPER_10MIN, ROOT

# one worker: its record, calibrated and tuned by the CLI, made once
pytestmark = pytest.mark.xdist_group("convert_orientation")

DEG = math.pi / 180
FAULTS = ROOT / "sample_logs" / "paper-faults.mcap"


@pytest.fixture(scope="module")
def tuned(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A record calibrated and tuned on the paper capture: its winner (b 0.995, no pre-filters) is not the
    chain the capture was made with (b 0.985, 5/5/5/5), which its tuning measured as the paper's."""
    path = tmp_path_factory.mktemp("rec") / "rec.json"
    assert hilstation("calibrate", str(PAPER_10MIN), "--out", str(path)).returncode == 0
    proc = hilstation("tune", str(PAPER_10MIN), "--record", str(path))
    assert proc.returncode == 0, proc.stderr
    return path


def _bag_covariances(out: Path, to: str) -> np.ndarray:  # type: ignore[type-arg]
    """(N, 9) every IMU message's orientation_covariance, in the bag's order."""
    if to == "ros2":
        store, reader_of, decode = get_typestore(Stores.ROS2_HUMBLE), Reader2, "deserialize_cdr"
    else:
        store, reader_of, decode = get_typestore(Stores.ROS1_NOETIC), Reader1, "deserialize_ros1"
    with reader_of(out) as reader:
        imu = [c for c in reader.connections if c.msgtype == "sensor_msgs/msg/Imu"]
        rows = [getattr(store, decode)(raw, c.msgtype).orientation_covariance for c, _, raw in reader.messages(imu)]
    return np.array(rows)


def _convert(capture: Path, out: Path, to: str, *extra: str) -> Path:
    proc = hilstation("convert", str(capture), "--to", to, "-o", str(out), *extra)
    assert proc.returncode == 0, proc.stderr
    return out


def _expected(entry: dict[str, Any]) -> list[float]:
    roll, pitch = (float(entry[k]) * DEG for k in ("sigma_roll_deg", "sigma_pitch_deg"))
    return [roll**2, 0.0, 0.0, 0.0, pitch**2, 0.0, 0.0, 0.0, 1e6]


@pytest.mark.parametrize(("to", "extra"), [("ros2", ()), ("ros1", ()), ("ros1", ("--calibrated",))])
def test_the_orientation_covariance_is_the_capture_time_chains_not_the_tuned_winners(
    tuned: Path, tmp_path: Path, to: str, extra: tuple[str, ...]
) -> None:
    tuning = json.loads(tuned.read_text())["tuning"]
    capture_chain = chain_of(load_capture(PAPER_10MIN).parameters)
    assert chain_of(tuning["winner"]) != capture_chain == chain_of(tuning["paper"])  # the case in point
    out = _convert(PAPER_10MIN, tmp_path / f"out.{to}", to, "--record", str(tuned), *extra)
    cov = _bag_covariances(out, to)
    assert cov.shape == (60_000, 9)
    np.testing.assert_allclose(cov, np.broadcast_to(_expected(tuning["paper"]), cov.shape), rtol=1e-12)
    assert not np.allclose(cov[0], _expected(tuning["winner"]))


def test_a_chain_the_record_did_not_measure_has_an_unknown_covariance_and_says_so(tuned: Path, tmp_path: Path) -> None:
    record = json.loads(tuned.read_text())
    record["tuning"]["paper"]["cf_b"] = 0.98  # the tuner measured another chain than the capture's
    record["tuning"].pop("by_fusion", None)
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(record))
    cov = _bag_covariances(_convert(PAPER_10MIN, tmp_path / "out.bag", "ros1", "--record", str(edited)), "ros1")
    assert not cov.any()  # REP-145: all zeros, covariance unknown; not the winner's
    table = pq.read_table(_convert(PAPER_10MIN, tmp_path / "out.parquet", "parquet", "--record", str(edited)))
    about = json.loads(table.schema.metadata[b"hilstation"])["orientation_covariance"]
    assert about["chain"] == "b 0.985 fusion 0 windows 5/5/5/5" and about["samples_unknown"] == 60_000
    assert about["from"].startswith("unknown: ") and "did not measure this chain" in about["from"]


def test_after_a_restart_the_filter_is_not_known_and_its_covariance_is_zeros(tuned: Path, tmp_path: Path) -> None:
    c = load_capture(FAULTS)
    (restart,) = np.flatnonzero(c.samples["host_flags"] & layout.HOST_NEW_BOOT)
    after = c.samples.size - int(restart)
    cov = _bag_covariances(_convert(FAULTS, tmp_path / "out.bag", "ros1", "--record", str(tuned)), "ros1")
    paper = _expected(json.loads(tuned.read_text())["tuning"]["paper"])
    unknown = ~cov.any(axis=1)
    assert np.count_nonzero(unknown) == after > 0
    np.testing.assert_allclose(cov[~unknown], np.broadcast_to(paper, (c.samples.size - after, 9)), rtol=1e-12)
    table = pq.read_table(_convert(FAULTS, tmp_path / "out.parquet", "parquet", "--record", str(tuned)))
    about = json.loads(table.schema.metadata[b"hilstation"])["orientation_covariance"]
    assert about["samples_unknown"] == after and about["from"].startswith("tuning.paper of ")


def test_the_start_chain_made_the_samples_of_its_generation_in_the_first_boot_only() -> None:
    generation = np.array([3, 3, 3, 4, 4, 3, 3, 3, 3])
    new_boot = np.array([1, 0, 0, 0, 0, 0, 0, 1, 0], dtype=bool)
    assert made_by_start_chain(generation, new_boot, 3).tolist() == [1, 1, 1, 0, 0, 1, 1, 0, 0]
    assert not made_by_start_chain(generation, new_boot, 5).any()


def test_chains_compare_as_the_board_holds_them() -> None:
    board = {"cf_b": 0.9850000143051147, "gyro_median_len": 5, "gyro_avg_len": 5, "accel_median_len": 5}
    board |= {"accel_avg_len": 5, "fusion": 0, "cf_ki": 0.0}
    old_record = {"cf_b": 0.985, "gyro_median_len": 5, "gyro_avg_len": 5, "accel_median_len": 5, "accel_avg_len": 5}
    assert chain_of(board) == chain_of(old_record) == Chain(float(np.float32(0.985)), 0, 0.0, (5, 5, 5, 5))
    assert chain_of({"cf_b": "x"}) is None
    record = {"tuning": {"winner": {**old_record, "sigma_roll_deg": 0.1, "sigma_pitch_deg": float("nan")}}}
    tuning = CalibrationRecord.from_json({"format": RECORD_FORMAT, "version": 1, **record}, source="r").tuning
    assert evaluated_chains(tuning) == {}  # a sigma that is not a number is no measurement
