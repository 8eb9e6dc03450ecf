"""Sensor records for the C firmware core's host build (`hs_fw_host --sensors`): one per produced sample.

A record is 7 little-endian int16: gyro x, y, z, accelerometer x, y, z (raw counts), temperature raw.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

RECORD = np.dtype([("gyro", "<i2", 3), ("accel", "<i2", 3), ("temp", "<i2")])


def encode_records(gyro_raw: npt.ArrayLike, accel_raw: npt.ArrayLike, temp_raw: npt.ArrayLike) -> bytes:
    """gyro_raw, accel_raw: counts, shape (N, 3); temp_raw: shape (N,). 14 * N bytes."""
    gyro = np.asarray(gyro_raw).reshape(-1, 3)
    rows = np.empty(gyro.shape[0], dtype=RECORD)
    rows["gyro"], rows["accel"], rows["temp"] = gyro, np.asarray(accel_raw).reshape(-1, 3), temp_raw
    return rows.tobytes()
