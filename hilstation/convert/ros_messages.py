"""sensor_msgs/Imu and Temperature messages of a whole series at once, serialised for ROS 2 (CDR) and
ROS 1 (pure).

Every message of a series has the same frame_id, so every message has the same layout: the series becomes
one (N, bytes) array whose rows are the messages, written by numpy in one pass instead of a Python object
per message. The layouts are checked against rosbags' own serialisers in the tests.

ROS 2, little-endian CDR: the 4-byte encapsulation header 00 01 00 00, then header.stamp (int32 sec,
uint32 nanosec), header.frame_id (uint32 length with its NUL, the bytes, NUL), padding to 8 (alignment
counts from after the encapsulation header), and the float64 fields: for Imu 37, orientation x y z w, its
covariance (9), angular_velocity (3), its covariance (9), linear_acceleration (3), its covariance (9); for
Temperature 2, temperature and variance. ROS 1: header.seq (uint32), stamp (uint32 secs, uint32 nsecs),
frame_id (uint32 length, the bytes), and the same float64 fields, packed.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hilstation.convert.imu import ImuSeries, quaternion_xyzw

U8 = npt.NDArray[np.uint8]
_DOUBLES = 37
UNKNOWN_ORIENTATION = (0.0, 0.0, 0.0, 1.0)  # what an Imu without an orientation estimate carries (REP-145)


def _doubles(s: ImuSeries) -> npt.NDArray[np.float64]:
    """(N, 37) float64 of every message, in the message's order."""
    n = s.stamp_ns.size
    out = np.empty((n, _DOUBLES))
    if s.roll_pitch_rad is None:
        out[:, 0:4] = UNKNOWN_ORIENTATION
    else:
        out[:, 0:4] = quaternion_xyzw(s.roll_pitch_rad[:, 0], s.roll_pitch_rad[:, 1])
    out[:, 4:13] = s.orientation_cov
    out[:, 13:16] = s.gyro_rad_s
    out[:, 16:25] = s.gyro_cov
    out[:, 25:28] = s.accel_m_s2
    out[:, 28:37] = s.accel_cov
    return out


def _sec_nsec(stamp_ns: npt.NDArray[np.int64]) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    return stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000


def cdr_rows(stamp_ns: npt.NDArray[np.int64], frame_id: str, doubles: npt.NDArray[np.float64]) -> U8:
    """(N, L) uint8: CDR messages of a header (stamp, frame_id) followed by the float64 fields doubles (N, k)."""
    name = frame_id.encode() + b"\x00"
    head = 12 + len(name)  # stamp (8), the string's length (4), the string: from after the encapsulation
    pad = -head % 8
    k = doubles.shape[1]
    rec = np.dtype(
        {
            "names": ["encap", "sec", "nanosec", "len", "name", "doubles"],
            "formats": ["<u4", "<i4", "<u4", "<u4", (np.void, len(name)), ("<f8", (k,))],
            "offsets": [0, 4, 8, 12, 16, 4 + head + pad],
            "itemsize": 4 + head + pad + 8 * k,
        }
    )
    out = np.zeros(stamp_ns.size, dtype=rec)
    out["encap"] = 0x00000100  # bytes 00 01 00 00: CDR, little-endian
    out["sec"], out["nanosec"] = _sec_nsec(stamp_ns)
    out["len"] = len(name)
    out["name"] = np.void(name)
    out["doubles"] = doubles
    return out.view(np.uint8).reshape(stamp_ns.size, rec.itemsize)


def ros1_rows(
    seq: npt.NDArray[np.int64], stamp_ns: npt.NDArray[np.int64], frame_id: str, doubles: npt.NDArray[np.float64]
) -> U8:
    """(N, L) uint8: ROS 1 messages of a header (seq, stamp, frame_id) followed by the float64 fields (N, k)."""
    name = frame_id.encode()
    k = doubles.shape[1]
    rec = np.dtype(
        {
            "names": ["seq", "secs", "nsecs", "len", "name", "doubles"],
            "formats": ["<u4", "<u4", "<u4", "<u4", (np.void, max(len(name), 1)), ("<f8", (k,))],
            "offsets": [0, 4, 8, 12, 16, 16 + len(name)],
            "itemsize": 16 + len(name) + 8 * k,
        }
    )
    out = np.zeros(stamp_ns.size, dtype=rec)
    out["seq"] = seq & 0xFFFFFFFF
    out["secs"], out["nsecs"] = _sec_nsec(stamp_ns)
    out["len"] = len(name)
    if name:
        out["name"] = np.void(name)
    out["doubles"] = doubles
    return out.view(np.uint8).reshape(stamp_ns.size, rec.itemsize)


def imu_cdr(s: ImuSeries, frame_id: str) -> U8:
    """(N, L) uint8: row k is sensor_msgs/msg/Imu message k in CDR (ROS 2)."""
    return cdr_rows(s.stamp_ns, frame_id, _doubles(s))


def imu_ros1(s: ImuSeries, frame_id: str) -> U8:
    """(N, L) uint8: row k is sensor_msgs/Imu message k (ROS 1); header.seq is the sample's sequence number."""
    return ros1_rows(s.sample_seq, s.stamp_ns, frame_id, _doubles(s))


def _temperature(s: ImuSeries) -> npt.NDArray[np.float64]:
    return np.stack([s.temp_degc, np.zeros_like(s.temp_degc)], axis=1)  # temperature degC, variance 0: unknown


def temperature_cdr(s: ImuSeries, frame_id: str) -> U8:
    """sensor_msgs/msg/Temperature of every sample (degC; variance 0, unknown), CDR."""
    return cdr_rows(s.stamp_ns, frame_id, _temperature(s))


def temperature_ros1(s: ImuSeries, frame_id: str) -> U8:
    """sensor_msgs/Temperature of every sample, ROS 1."""
    return ros1_rows(s.sample_seq, s.stamp_ns, frame_id, _temperature(s))
