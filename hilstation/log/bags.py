"""Writing IMU series as ROS bags with rosbags (an optional dependency: pip install 'hilstation[ros]').

ROS 2: a bag directory (metadata.yaml, version 8: Iron, Jazzy and later) whose storage is one MCAP file
with the ros2 profile, messages in CDR. ROS 1: a .bag file (format 2.0), as Kalibr, allan_variance_ros and
imu_utils read. Each message's log time is its header stamp.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hilstation.errors import UsageError

IMU = "sensor_msgs/msg/Imu"
TEMPERATURE = "sensor_msgs/msg/Temperature"
Progress = Callable[[int, int], None]  # (messages written, of)


def _rosbags() -> Any:
    try:
        import rosbags  # noqa: PLC0415 (optional: only these formats need it)
    except ImportError:
        raise UsageError("ROS bags need rosbags: pip install 'hilstation[ros]'") from None
    return rosbags


@dataclass(frozen=True)
class Topic:
    """One topic of a bag: its name, its message type (ROS 2 name), and each message's bytes (N, L)."""

    name: str
    msgtype: str
    rows: npt.NDArray[np.uint8]


def write_ros2(path: Path, stamps_ns: npt.NDArray[np.int64], topics: list[Topic], progress: Progress) -> None:
    """The topics' messages, each at its stamp (N,) ns, interleaved in time order."""
    _rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: PLC0415
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

    typestore = get_typestore(Stores.ROS2_HUMBLE)
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = [writer.add_connection(t.name, t.msgtype, typestore=typestore) for t in topics]
        _write_all(writer.write, conns, stamps_ns, topics, progress)


def write_ros1(path: Path, stamps_ns: npt.NDArray[np.int64], topics: list[Topic], progress: Progress) -> None:
    """The same for ROS 1 (the rows in ROS 1's serialisation)."""
    _rosbags()
    from rosbags.rosbag1 import Writer  # noqa: PLC0415
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

    typestore = get_typestore(Stores.ROS1_NOETIC)
    with Writer(path) as writer:
        conns = [writer.add_connection(t.name, t.msgtype, typestore=typestore) for t in topics]
        _write_all(writer.write, conns, stamps_ns, topics, progress)


def _write_all(
    write: Callable[[Any, int, bytes], None],
    conns: list[Any],
    stamps_ns: npt.NDArray[np.int64],
    topics: list[Topic],
    progress: Progress,
) -> None:
    n = stamps_ns.size
    stamps = stamps_ns.tolist()
    step = max(1, n // 100)
    for k in range(n):
        for conn, topic in zip(conns, topics, strict=True):
            write(conn, stamps[k], topic.rows[k].tobytes())
        if k % step == 0:
            progress(k, n)
    progress(n, n)
