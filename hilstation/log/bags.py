"""Writing IMU series as ROS bags with rosbags (an optional dependency: pip install 'hilstation[ros]').

ROS 2: a bag directory (metadata.yaml, version 8: Iron, Jazzy and later) whose storage is one MCAP file
with the ros2 profile, sensor_msgs/msg/Imu in CDR. ROS 1: a .bag file (format 2.0), sensor_msgs/Imu, as
Kalibr, allan_variance_ros and imu_utils read. Each message's log time is its header stamp.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hilstation.errors import UsageError

IMU_ROS2 = "sensor_msgs/msg/Imu"
Progress = Callable[[int, int], None]  # (messages written, of)


def _rosbags() -> Any:
    try:
        import rosbags  # noqa: PLC0415 (optional: only these formats need it)
    except ImportError:
        raise UsageError("ROS bags need rosbags: pip install 'hilstation[ros]'") from None
    return rosbags


def write_ros2(
    path: Path, topic: str, stamps_ns: npt.NDArray[np.int64], rows: npt.NDArray[np.uint8], progress: Progress
) -> None:
    """rows (N, L): the CDR bytes of each message (convert/ros_messages.py), stamps (N,) ns."""
    _rosbags()
    from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: PLC0415
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

    typestore = get_typestore(Stores.ROS2_HUMBLE)
    with Writer(path, version=8, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic, IMU_ROS2, typestore=typestore)
        _write_all(lambda t, data: writer.write(conn, t, data), stamps_ns, rows, progress)


def write_ros1(
    path: Path, topic: str, stamps_ns: npt.NDArray[np.int64], rows: npt.NDArray[np.uint8], progress: Progress
) -> None:
    """rows (N, L): the ROS 1 bytes of each message, stamps (N,) ns."""
    _rosbags()
    from rosbags.rosbag1 import Writer  # noqa: PLC0415
    from rosbags.typesys import Stores, get_typestore  # noqa: PLC0415

    typestore = get_typestore(Stores.ROS1_NOETIC)
    with Writer(path) as writer:
        conn = writer.add_connection(topic, IMU_ROS2, typestore=typestore)
        _write_all(lambda t, data: writer.write(conn, t, data), stamps_ns, rows, progress)


def _write_all(
    write: Callable[[int, bytes], None],
    stamps_ns: npt.NDArray[np.int64],
    rows: npt.NDArray[np.uint8],
    progress: Progress,
) -> None:
    n = rows.shape[0]
    stamps = stamps_ns.tolist()
    step = max(1, n // 100)
    for k in range(n):
        write(stamps[k], rows[k].tobytes())
        if k % step == 0:
            progress(k, n)
    progress(n, n)
