"""`hilstation import` of bags: the real recordings through convert and import again unchanged, bags that
rosbags wrote from other data, and what is refused."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from hilstation.log.reader import load_capture
from tests.conftest import hilstation
from tests.sample_logs import SAMPLE_LOGS

DEG = math.pi / 180
G = 9.80665
REAL = sorted(p for p in SAMPLE_LOGS.glob("*.mcap") if not p.name.startswith("paper"))  # the real recordings


def scale_args(capture: Path) -> list[str]:
    d = load_capture(capture).device
    return [
        "--preset",
        "generic",
        "--gyro-lsb-per-dps",
        repr(d["gyro_lsb_per_dps"]),
        "--accel-lsb-per-g",
        repr(d["accel_lsb_per_g"]),
        "--temp-lsb-per-degc",
        repr(d["temp_lsb_per_degc"]),
        "--temp-offset-degc",
        repr(d["temp_offset_degc"]),
    ]


def run(*args: str) -> None:
    proc = hilstation(*args)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.parametrize("capture", REAL, ids=lambda p: p.stem)
def test_the_real_recordings_come_back_from_a_bag_count_for_count(capture: Path, tmp_path: Path) -> None:
    to = "ros1" if "rotate" in capture.name else "ros2"  # both formats over the set, each once per file
    bag = tmp_path / ("bag.bag" if to == "ros1" else "bag")
    run("convert", str(capture), "--to", to, "-o", str(bag))
    back = tmp_path / "back.mcap"
    run("import", str(bag), *scale_args(capture), "--out", str(back))
    a, b = load_capture(capture), load_capture(back)
    for column in ("gyro_raw_lsb", "accel_raw_lsb"):
        np.testing.assert_array_equal(b.samples[column], a.samples[column])
    had_temp = load_capture(capture).meta("hilstation.source").get("temperature", True)
    if had_temp:
        np.testing.assert_array_equal(b.samples["temp_raw_lsb"], a.samples["temp_raw_lsb"])
    assert b.sample_period_s == pytest.approx(a.sample_period_s, rel=1e-6)
    src = b.meta("hilstation.source")
    assert src["format"] == ("ros1 bag" if to == "ros1" else "ros2 bag") and src["topic"] == "/imu/data"
    assert max(v for v in src["largest_remainder_counts"].values() if v is not None) < 1e-6


@pytest.mark.slow
def test_the_ten_minute_recordings_figures_are_unchanged(tmp_path: Path) -> None:
    capture = SAMPLE_LOGS / "mpu6050-10min.mcap"
    run("convert", str(capture), "--to", "ros2", "-o", str(tmp_path / "bag"))
    run("import", str(tmp_path / "bag"), "--preset", "mpu6050", "--out", str(tmp_path / "back.mcap"))
    figures = []
    for c in (capture, tmp_path / "back.mcap"):
        proc = hilstation("calibrate", str(c), "--out", str(tmp_path / f"{c.stem}.json"), "--json")
        assert proc.returncode == 0, proc.stderr
        st = json.loads(proc.stdout)["stationary"]
        figures.append(
            {
                a: (st["gyro"][a]["bias_dps"], st["gyro"][a]["sigma_dps"], st["gyro"][a]["allan_terms"]["N"]["value"])
                for a in "xyz"
            }
            | {f"accel {a}": st["accel"][a]["sigma_g"] for a in "xyz"}
        )
    assert figures[1] == figures[0]


def _imu(ts: Any, k: int, stamp_ns: int, gyro_rad_s: np.ndarray, accel_m_s2: np.ndarray) -> Any:  # type: ignore[type-arg]
    """A sensor_msgs/Imu of the typestore's own classes (ROS 1's header has a seq)."""
    types = ts.types
    stamp = types["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    header_type = types["std_msgs/msg/Header"]
    extra = {"seq": k} if "seq" in header_type.__dataclass_fields__ else {}
    vector = types["geometry_msgs/msg/Vector3"]
    return types["sensor_msgs/msg/Imu"](
        header=header_type(stamp=stamp, frame_id="other", **extra),
        orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.r_[-1.0, np.zeros(8)],
        angular_velocity=vector(x=gyro_rad_s[0], y=gyro_rad_s[1], z=gyro_rad_s[2]),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=vector(x=accel_m_s2[0], y=accel_m_s2[1], z=accel_m_s2[2]),
        linear_acceleration_covariance=np.zeros(9),
    )


def other_bag(
    path: Path,
    ros1: bool,
    gyro_counts: np.ndarray,
    accel_counts: np.ndarray,
    *,
    topics: tuple[str, ...] = ("/imu",),
    jitter: float = 0.0,
) -> None:  # type: ignore[type-arg]
    """A bag written by rosbags alone, of an MPU-6050 at 200 Hz: values computed from counts (plus jitter)."""
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    writer = Writer1(path) if ros1 else Writer2(path, version=8, storage_plugin=StoragePlugin.MCAP)
    with writer as w:
        conns = [w.add_connection(t, "sensor_msgs/msg/Imu", typestore=ts) for t in topics]
        serialize = ts.serialize_ros1 if ros1 else ts.serialize_cdr
        for k in range(gyro_counts.shape[0]):
            stamp = 1_600_000_000 * 10**9 + k * 5_000_000
            msg = _imu(ts, k, stamp, gyro_counts[k] / 131.0 * DEG + jitter, accel_counts[k] / 4096.0 * G)
            for conn in conns:
                w.write(conn, stamp, serialize(msg, "sensor_msgs/msg/Imu"))


@pytest.mark.parametrize("ros1", [False, True], ids=["ros2", "ros1"])
def test_a_bag_rosbags_wrote_from_other_data_imports(ros1: bool, tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    gyro = rng.integers(-500, 500, (2000, 3))
    accel = rng.integers(-4000, 4000, (2000, 3))
    bag = tmp_path / ("other.bag" if ros1 else "other")
    other_bag(bag, ros1, gyro, accel)
    out = tmp_path / "c.mcap"
    run("import", str(bag), "--preset", "mpu6050", "--out", str(out))
    c = load_capture(out)
    np.testing.assert_array_equal(c.samples["gyro_raw_lsb"], gyro)
    np.testing.assert_array_equal(c.samples["accel_raw_lsb"], accel)
    assert c.sample_period_s == pytest.approx(0.005)
    np.testing.assert_array_equal(c.host_time_ns, 1_600_000_000 * 10**9 + np.arange(2000) * 5_000_000)
    src = c.meta("hilstation.source")
    assert src["scales_applied"]["gyro_lsb_per_dps"] == 131.0 and src["temperature_topic"] is None


def test_what_a_bag_import_refuses_says_why_in_one_line(tmp_path: Path) -> None:
    rng = np.random.default_rng(4)
    gyro, accel = rng.integers(-500, 500, (300, 3)), rng.integers(-4000, 4000, (300, 3))
    two = tmp_path / "two"
    other_bag(two, False, gyro, accel, topics=("/imu/a", "/imu/b"))
    cases = {
        "several": (
            ["import", str(two), "--preset", "mpu6050"],
            "2 sensor_msgs/Imu topics (/imu/a, /imu/b): choose one with --topic",
        ),
        "missing": (["import", str(two), "--preset", "mpu6050", "--topic", "/nope"], "has no topic /nope"),
        "no scales": (["import", str(two), "--preset", "generic", "--topic", "/imu/a"], "give --gyro-lsb-per-dps"),
    }
    jittered = tmp_path / "jit"
    other_bag(jittered, False, gyro, accel, jitter=1e-4)
    cases["not counts"] = (["import", str(jittered), "--preset", "mpu6050"], "not whole counts at 131 LSB/(deg/s)")
    for name, (args, message) in cases.items():
        proc = hilstation(*args, "--out", str(tmp_path / f"{name}.mcap"))
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, (name, proc.stderr)
        assert message in proc.stderr, (name, proc.stderr)
        assert not (tmp_path / f"{name}.mcap").exists()
    run("import", str(jittered), "--preset", "mpu6050", "--quantize", "--out", str(tmp_path / "q.mcap"))
    src = load_capture(tmp_path / "q.mcap").meta("hilstation.source")
    assert src["rounded"] is True and 0.1 < src["largest_remainder_counts"]["gyro"] <= 0.5
    run("import", str(two), "--preset", "mpu6050", "--topic", "/imu/b", "--out", str(tmp_path / "b.mcap"))
    np.testing.assert_array_equal(load_capture(tmp_path / "b.mcap").samples["gyro_raw_lsb"], gyro)
