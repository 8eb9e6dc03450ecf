"""The capture file layout (docs/log-format.md): channels, the sample struct, metadata names.

Samples are a fixed-layout ros2msg struct in CDR (a 4-byte encapsulation header, then the fields
naturally aligned, little-endian), so generic MCAP and ROS 2 tools decode them and hilstation loads
them vectorised.
"""

from __future__ import annotations

import struct

import numpy as np
import numpy.typing as npt

from hilstation.protocol.sample_block import SAMPLE_ROW

FORMAT_VERSION = "1"
PROFILE = "hilstation"

SAMPLE_TOPIC = "/imu/sample"
STATUS_TOPIC = "/device/status"
EVENT_TOPIC = "/capture/event"
LOG_TOPIC = "/device/log"
RAW_TOPIC = "/raw/frames"

SAMPLE_SCHEMA_NAME = "hilstation_msgs/msg/ImuSample"
SAMPLE_SCHEMA = """\
# One synchronous sample of the board's gyro and accelerometer, as the board sent it (raw counts).
# Scale factors are in the hilstation.device metadata record (gyro_lsb_per_dps, accel_lsb_per_g, ...).
uint64 device_time_us      # board time of the sensor read, microseconds since its boot
uint32 sample_seq          # counts every sample the board produced since boot; gaps are exact loss
uint16 param_generation    # generation of the parameter set the board's filter used
uint16 sample_flags        # SampleFlag bits (PROTOCOL.md)
int16[3] gyro_raw_lsb      # ITG-3200 counts x, y, z
int16[3] accel_raw_lsb     # ADXL345 counts x, y, z
int16 temp_raw_lsb         # die temperature counts
uint16 host_flags          # 1: samples lost just before this one; 2: first after a reconnect; 4: first of a new boot
float32 pitch_deg          # the board's own complementary-filtered pitch
float32 roll_deg           # the board's own complementary-filtered roll
"""
CDR_LE_HEADER = b"\x00\x01\x00\x00"

HOST_GAP_BEFORE = 1
HOST_AFTER_RECONNECT = 2
HOST_NEW_BOOT = 4  # the board booted since the previous sample: sample_seq and device time restarted

_SAMPLE = struct.Struct("<4sQIHH3h3hhHff")
SAMPLE_BYTES = _SAMPLE.size  # 44

SAMPLE_DTYPE = np.dtype(
    {
        "names": [
            "cdr",
            "device_time_us",
            "sample_seq",
            "param_generation",
            "sample_flags",
            "gyro_raw_lsb",
            "accel_raw_lsb",
            "temp_raw_lsb",
            "host_flags",
            "pitch_deg",
            "roll_deg",
        ],
        "formats": ["<u4", "<u8", "<u4", "<u2", "<u2", ("<i2", (3,)), ("<i2", (3,)), "<i2", "<u2", "<f4", "<f4"],
        "offsets": [0, 4, 12, 16, 18, 20, 26, 32, 34, 36, 40],
        "itemsize": SAMPLE_BYTES,
    }
)

# metadata record names
META_CAPTURE = "hilstation.capture"
META_DEVICE = "hilstation.device"
META_PARAMETERS = "hilstation.parameters"
META_HOST = "hilstation.host"
META_SOURCE = "hilstation.source"  # imported files: where the data came from
META_SUMMARY = "hilstation.summary"


def pack_sample_cdr(  # noqa: PLR0917 - positional on purpose: the per-sample path
    device_time_us: int,
    sample_seq: int,
    param_generation: int,
    sample_flags: int,
    gyro_raw_lsb: tuple[int, int, int],
    accel_raw_lsb: tuple[int, int, int],
    temp_raw_lsb: int,
    host_flags: int,
    pitch_deg: float,
    roll_deg: float,
) -> bytes:
    """One /imu/sample message payload (CDR, 44 bytes)."""
    return _SAMPLE.pack(
        CDR_LE_HEADER,
        device_time_us,
        sample_seq,
        param_generation,
        sample_flags,
        *gyro_raw_lsb,
        *accel_raw_lsb,
        temp_raw_lsb,
        host_flags,
        pitch_deg,
        roll_deg,
    )


def _cdr_gather() -> npt.NDArray[np.intp]:
    """For each byte of a CDR sample (host_flags 0), where it comes from in a SAMPLE_ROW's bytes followed by
    the CDR header and two zero bytes: pack_samples_cdr is then one gather."""
    width = SAMPLE_ROW.itemsize
    source = {name: SAMPLE_ROW.fields[name][1] for name in SAMPLE_ROW.names or ()}  # type: ignore[index]
    index = np.empty(SAMPLE_BYTES, dtype=np.intp)
    for name in SAMPLE_DTYPE.names or ():
        dtype, offset = SAMPLE_DTYPE.fields[name][:2]  # type: ignore[index]
        size = dtype.itemsize
        if name == "cdr":
            index[offset : offset + size] = np.arange(width, width + 4)
        elif name == "host_flags":
            index[offset : offset + size] = width + 4
        else:
            index[offset : offset + size] = np.arange(source[name], source[name] + size)
    return index


_CDR_GATHER = _cdr_gather()
_CDR_TAIL = np.frombuffer(CDR_LE_HEADER + b"\x00", dtype=np.uint8)


def pack_samples_cdr(rows: npt.NDArray[np.void]) -> npt.NDArray[np.uint8]:
    """Many /imu/sample payloads at once, host_flags 0: rows is (n,) of protocol.sample_block.SAMPLE_ROW;
    returns (n, SAMPLE_BYTES), row i the bytes pack_sample_cdr gives for sample i."""
    n = len(rows)
    source = np.empty((n, rows.dtype.itemsize + len(_CDR_TAIL)), dtype=np.uint8)
    source[:, : rows.dtype.itemsize] = np.ascontiguousarray(rows).view(np.uint8).reshape(n, rows.dtype.itemsize)
    source[:, rows.dtype.itemsize :] = _CDR_TAIL
    return source[:, _CDR_GATHER]
