"""`hilstation convert`: the bags read back with rosbags, the Parquet with pyarrow, the CSV as text, and
each value what the capture says in SI units on the device's clock."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from mcap.reader import make_reader
from rosbags.rosbag1 import Reader as Reader1
from rosbags.rosbag2 import Reader as Reader2
from rosbags.typesys import Stores, get_typestore

from hilstation.convert.imu import G_MPS2
from hilstation.log.reader import Capture, load_capture
from tests.conftest import hilstation
from tests.sample_logs import PAPER_10MIN

pytestmark = pytest.mark.xdist_group("convert")  # one worker: its captures and record, made once

DEG = math.pi / 180


@pytest.fixture(scope="module")
def capture() -> Capture:
    return load_capture(PAPER_10MIN)


@pytest.fixture(scope="module")
def record(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "rec.json"
    assert hilstation("calibrate", str(PAPER_10MIN), "--out", str(path)).returncode == 0
    return path


def convert(tmp: Path, to: str, *extra: str) -> Path:
    out = tmp / f"out.{to}"
    proc = hilstation("convert", str(PAPER_10MIN), "--to", to, "-o", str(out), *extra)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.count("\n") == 1  # no progress when not a terminal
    # a bag holds two messages a sample (IMU and temperature), a table one row a sample: each said as it is
    n = load_capture(PAPER_10MIN).samples.size
    said = f"{2 * n} messages ({n} samples on " if to in ("ros1", "ros2") else f"{n} rows,"
    assert f"{out}: {said}" in proc.stderr, proc.stderr
    return out


def expected_stamps(c: Capture) -> np.ndarray:  # type: ignore[type-arg]
    t = c.samples["device_time_us"].astype(np.int64)
    return c.host_time_ns[0] + (t - t[0]) * 1000


def check_messages(c: Capture, messages: list[tuple[int, object]], *, ros1: bool) -> None:
    assert len(messages) == c.samples.size
    stamps = expected_stamps(c)
    picks = [0, 1, 777, c.samples.size - 1]
    for k in picks:
        t, m = messages[k]
        stamp = m.header.stamp  # type: ignore[attr-defined]
        ns = stamp.sec * 10**9 + stamp.nanosec
        assert t == ns == stamps[k]
        g = c.samples["gyro_raw_lsb"][k] / c.scale("gyro_lsb_per_dps") * DEG
        a = c.samples["accel_raw_lsb"][k] / c.scale("accel_lsb_per_g") * G_MPS2
        w, f = m.angular_velocity, m.linear_acceleration  # type: ignore[attr-defined]
        np.testing.assert_allclose([w.x, w.y, w.z], g, rtol=1e-12)
        np.testing.assert_allclose([f.x, f.y, f.z], a, rtol=1e-12)
        assert m.header.frame_id == "imu_link"  # type: ignore[attr-defined]
        if ros1:
            assert m.header.seq == c.samples["sample_seq"][k]  # type: ignore[attr-defined]
        q = m.orientation  # type: ignore[attr-defined]
        roll = math.atan2(2 * (q.w * q.x + q.y * q.z), 1 - 2 * (q.x**2 + q.y**2))
        pitch = math.asin(2 * (q.w * q.y - q.z * q.x))
        assert roll == pytest.approx(c.samples["roll_deg"][k] * DEG, abs=1e-9)
        assert pitch == pytest.approx(c.samples["pitch_deg"][k] * DEG, abs=1e-9)
    # the device's clock: 10 ms a sample, whatever the host's arrival times did
    assert np.all(np.diff([t for t, _ in messages]) == 10_000_000)


def test_a_ros2_bag_reads_back_with_rosbags(capture: Capture, tmp_path: Path) -> None:
    out = convert(tmp_path, "ros2", "--topic", "/imu/raw")
    assert (out / "metadata.yaml").exists()
    (storage,) = out.glob("*.mcap")
    assert storage.name == "out.ros2.mcap"
    with storage.open("rb") as f:
        assert make_reader(f).get_header().profile == "ros2"
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    with Reader2(out) as reader:
        imu, temp = reader.connections
        assert (imu.topic, imu.msgtype) == ("/imu/raw", "sensor_msgs/msg/Imu")
        assert (temp.topic, temp.msgtype) == ("/imu/temperature", "sensor_msgs/msg/Temperature")
        messages = [(t, typestore.deserialize_cdr(raw, imu.msgtype)) for _, t, raw in reader.messages([imu])]
        temps = [typestore.deserialize_cdr(raw, temp.msgtype).temperature for _, _, raw in reader.messages([temp])]
    check_messages(capture, messages, ros1=False)
    np.testing.assert_allclose(temps, capture.temp_degc, rtol=1e-12)
    m = messages[0][1]
    assert list(m.angular_velocity_covariance) == [0.0] * 9  # no record: covariance unknown (REP-145)


def test_a_ros1_bag_reads_back_with_rosbags(capture: Capture, tmp_path: Path) -> None:
    out = convert(tmp_path, "ros1")
    typestore = get_typestore(Stores.ROS1_NOETIC)
    with Reader1(out) as reader:
        imu, temp = sorted(reader.connections, key=lambda c: c.topic)
        assert (imu.topic, imu.msgtype) == ("/imu/data", "sensor_msgs/msg/Imu")
        assert (temp.topic, temp.msgtype) == ("/imu/temperature", "sensor_msgs/msg/Temperature")
        messages = [(t, typestore.deserialize_ros1(raw, imu.msgtype)) for _, t, raw in reader.messages([imu])]
        temps = [typestore.deserialize_ros1(raw, temp.msgtype).temperature for _, _, raw in reader.messages([temp])]
    check_messages(capture, messages, ros1=True)
    np.testing.assert_allclose(temps, capture.temp_degc, rtol=1e-12)


@pytest.mark.slow
def test_calibrated_bags_subtract_the_record_and_carry_its_noise(
    capture: Capture, record: Path, tmp_path: Path
) -> None:
    out = convert(tmp_path, "ros2", "--record", str(record), "--calibrated", "--no-orientation")
    typestore = get_typestore(Stores.ROS2_HUMBLE)
    with Reader2(out) as reader:
        imu = [c for c in reader.connections if c.msgtype == "sensor_msgs/msg/Imu"]
        msgs = [typestore.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages(imu)]
    rec = json.loads(record.read_text())
    gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z] for m in msgs])
    np.testing.assert_allclose(gyro.mean(axis=0), 0.0, atol=1e-12)  # the record's bias is this capture's mean
    sigma = [rec["stationary"]["gyro"][a]["sigma_dps"] * DEG for a in "xyz"]
    cov = np.array(msgs[0].angular_velocity_covariance).reshape(3, 3)
    np.testing.assert_allclose(np.diag(cov), np.square(sigma), rtol=1e-12)
    assert cov[0, 1] == cov[1, 2] == 0.0
    accel_sigma = [rec["stationary"]["accel"][a]["sigma_g"] * G_MPS2 for a in "xyz"]
    np.testing.assert_allclose(
        np.diag(np.array(msgs[0].linear_acceleration_covariance).reshape(3, 3)), np.square(accel_sigma)
    )
    assert msgs[0].orientation_covariance[0] == -1.0  # REP-145: no orientation estimate
    z = np.mean([m.linear_acceleration.z for m in msgs])
    assert z == pytest.approx(G_MPS2, abs=1e-9)  # offsets taken off: 1 g up


def test_parquet_and_csv_hold_the_same_table(capture: Capture, tmp_path: Path) -> None:
    table = pq.read_table(convert(tmp_path, "parquet"))
    about = json.loads(table.schema.metadata[b"hilstation"])
    assert about["samples"] == capture.samples.size and about["calibration_applied"] is False
    cols = table.to_pydict()
    np.testing.assert_array_equal(cols["stamp_ns"], expected_stamps(capture))
    np.testing.assert_allclose(
        cols["gyro_y_rad_s"],
        capture.samples["gyro_raw_lsb"][:, 1] / capture.scale("gyro_lsb_per_dps") * DEG,
        rtol=1e-12,
    )
    np.testing.assert_allclose(cols["temp_degc"], capture.temp_degc, rtol=1e-12)
    np.testing.assert_allclose(cols["board_pitch_rad"], capture.samples["pitch_deg"] * DEG, atol=1e-9)
    text = convert(tmp_path, "csv").read_text().splitlines()
    comments = [line[2:] for line in text if line.startswith("# ")]
    assert json.loads("\n".join(comments))["samples"] == capture.samples.size
    body = [line for line in text if not line.startswith("#")]
    assert body[0].split(",") == list(cols)
    rows = np.array([[float(v) for v in line.split(",")] for line in body[1:]])
    assert rows.shape == (capture.samples.size, len(cols))
    for i, name in enumerate(cols):
        np.testing.assert_allclose(rows[:, i], cols[name], rtol=1e-8, atol=1e-12, err_msg=name)


def test_mistakes_are_one_line_and_leave_nothing(tmp_path: Path) -> None:
    out = tmp_path / "x.bag"
    out.write_text("keep me")
    proc = hilstation("convert", str(PAPER_10MIN), "--to", "ros1", "-o", str(out))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "exists" in proc.stderr
    assert out.read_text() == "keep me"
    missing = tmp_path / "none.json"
    proc = hilstation(
        "convert", str(PAPER_10MIN), "--to", "csv", "-o", str(tmp_path / "y.csv"), "--record", str(missing)
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "no calibration record" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.bag"]


def test_calibrated_tables_apply_the_records_thermal_compensation(
    capture: Capture, record: Path, tmp_path: Path
) -> None:
    # the record with a thermal compensation (a steep linear one, so it shows) about 20 degC: the table's rates
    # are the counts less the bias and less c1 (T - 20), T each sample's die temperature, clipped to the range
    rec = json.loads(record.read_text())
    rec["parameters"] |= {
        "thermal_enable": 1,
        "thermal_t_ref_c": 20.0,
        "thermal_t_min_c": 10.0,
        "thermal_t_max_c": 25.2,
        "gyro_tc1_y_dps_per_c": 0.5,
        "accel_tc1_z_g_per_c": 0.01,
    }
    thermal = tmp_path / "thermal.json"
    thermal.write_text(json.dumps(rec))
    table = pq.read_table(convert(tmp_path, "parquet", "--record", str(thermal), "--calibrated")).to_pydict()
    about = json.loads(pq.read_schema(tmp_path / "out.parquet").metadata[b"hilstation"])
    assert about["thermal_compensation_applied"] is True
    t = np.clip(capture.temp_degc, 10.0, float(np.float32(25.2)))  # the board's parameter: a float32
    gyro_y = capture.samples["gyro_raw_lsb"][:, 1] / capture.scale("gyro_lsb_per_dps")
    want = (gyro_y - rec["parameters"]["gyro_bias_y_dps"] - 0.5 * (t - 20.0)) * DEG
    np.testing.assert_allclose(table["gyro_y_rad_s"], want, rtol=1e-12, atol=1e-15)
    accel_z = capture.samples["accel_raw_lsb"][:, 2] / capture.scale("accel_lsb_per_g")
    want_z = (accel_z - rec["parameters"]["accel_offset_z_g"] - float(np.float32(0.01)) * (t - 20.0)) * G_MPS2
    np.testing.assert_allclose(table["accel_z_m_s2"], want_z, rtol=1e-12, atol=1e-12)
    assert (capture.temp_degc > 25.2).any()  # the clip was exercised (the paper board warms past 25.2 degC)
