"""Reading sensor_msgs/Imu from ROS 2 bags, ROS 2 MCAP files and ROS 1 bags (rosbags), as counts.

A capture keeps raw counts, so the SI values of a bag (rad/s, m/s^2) are turned back into counts at the
scales given (a preset or the scale options): values that a driver computed from counts come back exactly;
others are refused unless rounding is asked for, and the source record says how far from whole counts they
were. The temperature comes from a sensor_msgs/Temperature topic when there is one. Samples are taken as
uniformly spaced at N/duration of the header stamps, as for CSV input; each stamp is kept as its log time.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hilstation.errors import UsageError
from hilstation.log.importers import ImportedData, Preset, uniform_period_us
from hilstation.log.mcap_format import MAGIC as MCAP_MAGIC
from hilstation.units import G_MPS2, RAD_PER_DEG

IMU_TYPES = ("sensor_msgs/msg/Imu", "sensor_msgs/Imu")
TEMPERATURE_TYPES = ("sensor_msgs/msg/Temperature", "sensor_msgs/Temperature")
ROS1_MAGIC = b"#ROSBAG V2.0"


def is_bag(path: Path) -> bool:
    """A ROS 2 bag directory, an MCAP file that is not a hilstation capture, or a ROS 1 bag."""
    if path.is_dir():
        return (path / "metadata.yaml").exists()
    head = _head(path)
    if head.startswith(ROS1_MAGIC):
        return True
    return head.startswith(MCAP_MAGIC) and b"hilstation" not in head[:64]


def _reader(path: Path) -> Any:
    try:
        from rosbags.highlevel import AnyReader  # noqa: PLC0415 (optional: only bags need it)
        from rosbags.rosbag1 import Reader as Reader1  # noqa: PLC0415
    except ImportError:
        raise UsageError("reading bags needs rosbags: pip install 'hilstation[ros]'") from None
    if path.is_file() and path.suffix != ".bag" and _head(path).startswith(ROS1_MAGIC):
        return "ros1", Reader1(path)
    return "ros1" if path.suffix == ".bag" else "ros2", AnyReader([path])


def _pick(connections: list[Any], types: tuple[str, ...], topic: str | None, what: str, path: Path) -> Any:
    if topic is not None:
        named = [c for c in connections if c.topic == topic]
        if not named:
            raise UsageError(f"{path} has no topic {topic}; its topics: {_topics(connections)}")
        if named[0].msgtype not in types:
            raise UsageError(f"{path}: {topic} is {named[0].msgtype}, not {types[0]}")
        return named[0]
    found = [c for c in connections if c.msgtype in types]
    if len(found) > 1:
        raise UsageError(
            f"{path} has {len(found)} {what} topics ({', '.join(c.topic for c in found)}): choose one with --topic"
        )
    return found[0] if found else None


def _topics(connections: list[Any]) -> str:
    return ", ".join(f"{c.topic} ({c.msgtype})" for c in connections) or "none"


def _counts(
    values: npt.NDArray[np.float64], what: str, scale_note: str, quantize: bool
) -> tuple[npt.NDArray[np.int64], float]:
    if not np.all(np.isfinite(values)):
        raise UsageError(f"{what}: the bag has missing or non-finite values")
    rounded = np.rint(values)
    remainder = float(np.max(np.abs(values - rounded))) if values.size else 0.0
    if remainder > 1e-6 and not quantize:
        raise UsageError(
            f"{what}: the values are not whole counts at {scale_note} (up to {remainder:.3f} counts off): give the "
            "sensor's scale, or --quantize to round them"
        )
    if rounded.size and (rounded.min() < -32768 or rounded.max() > 32767):
        raise UsageError(f"{what}: at {scale_note} the values run past the 16-bit range: a smaller scale is needed")
    return rounded.astype(np.int64), remainder


def read_bag(
    path: Path, preset: Preset, *, topic: str | None, temp_topic: str | None, rate_hz: float | None, quantize: bool
) -> ImportedData:
    """The IMU topic of a bag (the only sensor_msgs/Imu one, or `topic`) as an import."""
    if preset.gyro_lsb_per_dps is None or preset.accel_lsb_per_g is None:
        raise UsageError(f"preset {preset.name} has no scales for a bag: give --gyro-lsb-per-dps and --accel-lsb-per-g")
    kind, reader = _reader(path)
    try:
        with reader as r:
            connections = list(r.connections)
            imu = _pick(connections, IMU_TYPES, topic, "sensor_msgs/Imu", path)
            if imu is None:
                raise UsageError(f"{path} has no sensor_msgs/Imu topic; its topics: {_topics(connections)}")
            temp = _pick(connections, TEMPERATURE_TYPES, temp_topic, "sensor_msgs/Temperature", path)
            deserialize = r.deserialize if hasattr(r, "deserialize") else _ros1_deserializer()
            stamps, gyro, accel = [], [], []
            for conn, _t, raw in r.messages(connections=[imu]):
                m = deserialize(raw, conn.msgtype)
                stamps.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
                w, f = m.angular_velocity, m.linear_acceleration
                gyro.append((w.x, w.y, w.z))
                accel.append((f.x, f.y, f.z))
            temps: dict[int, float] = {}
            if temp is not None:
                for conn, _t, raw in r.messages(connections=[temp]):
                    m = deserialize(raw, conn.msgtype)
                    temps[m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec] = m.temperature
    except UsageError:
        raise
    except Exception as exc:  # rosbags' own errors: a damaged or unsupported bag
        raise UsageError(f"{path}: not a bag rosbags can read ({type(exc).__name__}: {exc})") from None
    if len(stamps) < 2:
        raise UsageError(f"{path}: {imu.topic} has {len(stamps)} messages; a capture needs at least 2")
    stamp_ns = np.array(stamps, dtype=np.int64)
    t_s = (stamp_ns - stamp_ns[0]) / 1e9
    period_us, timing = uniform_period_us(t_s, rate_hz, "header stamps")
    gyro_note = f"{preset.gyro_lsb_per_dps:g} LSB/(deg/s)"
    accel_note = f"{preset.accel_lsb_per_g:g} LSB/g"
    g_counts, g_rem = _counts(np.array(gyro) / RAD_PER_DEG * preset.gyro_lsb_per_dps, "gyro", gyro_note, quantize)
    a_counts, a_rem = _counts(np.array(accel) / G_MPS2 * preset.accel_lsb_per_g, "accelerometer", accel_note, quantize)
    temp_counts = None
    t_rem = None
    if temps:
        values = np.array([temps.get(int(s), float("nan")) for s in stamp_ns])
        if np.all(np.isfinite(values)):
            note = f"{preset.temp_lsb_per_degc:g} LSB/degC from {preset.temp_offset_degc:g} degC"
            temp_counts, t_rem = _counts(
                (values - preset.temp_offset_degc) * preset.temp_lsb_per_degc, "temperature", note, True
            )
    return ImportedData(
        gyro_raw_lsb=g_counts,
        accel_raw_lsb=a_counts,
        temp_raw_lsb=temp_counts,
        sample_period_us=period_us,
        gyro_lsb_per_dps=preset.gyro_lsb_per_dps,
        accel_lsb_per_g=preset.accel_lsb_per_g,
        temp_lsb_per_degc=preset.temp_lsb_per_degc,
        temp_offset_degc=preset.temp_offset_degc,
        source_time_ns=stamp_ns,  # each message's header stamp, ns since the Unix epoch
        source={
            "format": f"{kind} bag" if path.is_dir() or kind == "ros1" else "ros2 mcap",
            "files": [{"path": str(path), "sha256": _digest(path), "rows": int(stamp_ns.size)}],
            "topic": imu.topic,
            "msgtype": imu.msgtype,
            "temperature_topic": temp.topic if temp is not None and temp_counts is not None else None,
            "preset": preset.name,
            "preset_description": preset.description,
            "units_in_source": {"gyro": "rad/s", "accel": "m/s^2 (9.80665 per g)", "temperature": "degC"},
            "scales_applied": {
                "gyro_lsb_per_dps": preset.gyro_lsb_per_dps,
                "accel_lsb_per_g": preset.accel_lsb_per_g,
                "temp_lsb_per_degc": preset.temp_lsb_per_degc,
                "temp_offset_degc": preset.temp_offset_degc,
            },
            "largest_remainder_counts": {"gyro": g_rem, "accel": a_rem, "temperature": t_rem},
            "rounded": quantize,
            "timing": timing,
        },
    )


def _ros1_deserializer() -> Any:
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

    return get_typestore(Stores.ROS1_NOETIC).deserialize_ros1


def _head(path: Path) -> bytes:
    """The file's first 4 KiB (b"" if it cannot be read)."""
    try:
        with path.open("rb") as f:
            return f.read(4096)
    except OSError:
        return b""


def _digest(path: Path) -> str:
    """sha256 of the file, or of a bag directory's files in name order, read in blocks (bags are large)."""
    h = hashlib.sha256()
    for p in sorted(path.rglob("*")) if path.is_dir() else [path]:
        if p.is_file():
            with p.open("rb") as f:
                h.update(hashlib.file_digest(f, "sha256").digest())
    return h.hexdigest()
