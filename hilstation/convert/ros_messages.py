"""sensor_msgs/Imu messages of a whole series at once, serialised for ROS 2 (CDR) and ROS 1 (pure).

Every message of a series has the same frame_id, so every message has the same layout: the series becomes
one (N, bytes) array whose rows are the messages, written by numpy in one pass instead of a Python object
per message. The layouts are checked against rosbags' own serialisers in the tests.

ROS 2, little-endian CDR: the 4-byte encapsulation header 00 01 00 00, then header.stamp (int32 sec,
uint32 nanosec), header.frame_id (uint32 length with its NUL, the bytes, NUL), padding to 8 (alignment
counts from after the encapsulation header), and 37 float64: orientation x y z w, its covariance (9),
angular_velocity (3), its covariance (9), linear_acceleration (3), its covariance (9).
ROS 1: header.seq (uint32), stamp (uint32 secs, uint32 nsecs), frame_id (uint32 length, the bytes), and
the same 37 float64, packed.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hilstation.convert.imu import ImuSeries

U8 = npt.NDArray[np.uint8]
_DOUBLES = 37
UNKNOWN_ORIENTATION = (0.0, 0.0, 0.0, 1.0)  # what an Imu without an orientation estimate carries (REP-145)


def _doubles(s: ImuSeries) -> npt.NDArray[np.float64]:
    """(N, 37) float64 of every message, in the message's order."""
    n = s.stamp_ns.size
    out = np.empty((n, _DOUBLES))
    out[:, 0:4] = s.orientation_xyzw if s.orientation_xyzw is not None else UNKNOWN_ORIENTATION
    out[:, 4:13] = s.orientation_cov
    out[:, 13:16] = s.gyro_rad_s
    out[:, 16:25] = s.gyro_cov
    out[:, 25:28] = s.accel_m_s2
    out[:, 28:37] = s.accel_cov
    return out


def _sec_nsec(stamp_ns: npt.NDArray[np.int64]) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    return stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000


def imu_cdr(s: ImuSeries, frame_id: str) -> U8:
    """(N, L) uint8: row k is message k's CDR bytes (ROS 2)."""
    name = frame_id.encode() + b"\x00"
    head = 12 + len(name)  # stamp (8), the string's length (4), the string: from after the encapsulation
    pad = -head % 8
    rec = np.dtype(
        {
            "names": ["encap", "sec", "nanosec", "len", "name", "doubles"],
            "formats": ["<u4", "<i4", "<u4", "<u4", (np.void, len(name)), ("<f8", (_DOUBLES,))],
            "offsets": [0, 4, 8, 12, 16, 4 + head + pad],
            "itemsize": 4 + head + pad + 8 * _DOUBLES,
        }
    )
    out = np.zeros(s.stamp_ns.size, dtype=rec)
    out["encap"] = 0x00000100  # bytes 00 01 00 00: CDR, little-endian
    sec, nsec = _sec_nsec(s.stamp_ns)
    out["sec"], out["nanosec"] = sec, nsec
    out["len"] = len(name)
    out["name"] = np.void(name)
    out["doubles"] = _doubles(s)
    return out.view(np.uint8).reshape(s.stamp_ns.size, rec.itemsize)


def imu_ros1(s: ImuSeries, frame_id: str) -> U8:
    """(N, L) uint8: row k is message k's ROS 1 serialisation; header.seq is the sample's sequence number."""
    name = frame_id.encode()
    rec = np.dtype(
        {
            "names": ["seq", "secs", "nsecs", "len", "name", "doubles"],
            "formats": ["<u4", "<u4", "<u4", "<u4", (np.void, max(len(name), 1)), ("<f8", (_DOUBLES,))],
            "offsets": [0, 4, 8, 12, 16, 16 + len(name)],
            "itemsize": 16 + len(name) + 8 * _DOUBLES,
        }
    )
    out = np.zeros(s.stamp_ns.size, dtype=rec)
    out["seq"] = s.sample_seq & 0xFFFFFFFF
    sec, nsec = _sec_nsec(s.stamp_ns)
    out["secs"], out["nsecs"] = sec, nsec
    out["len"] = len(name)
    if name:
        out["name"] = np.void(name)
    out["doubles"] = _doubles(s)
    return out.view(np.uint8).reshape(s.stamp_ns.size, rec.itemsize)
