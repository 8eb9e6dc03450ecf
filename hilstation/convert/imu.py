"""A capture's samples as IMU measurements in SI units, as sensor_msgs/Imu and table users expect (pure).

Rates in rad/s and specific force in m/s^2 (standard gravity 9.80665 m/s^2 per g), calibration applied or
not; time stamps on the device's clock, anchored at the host's receive time of each boot's first sample
(the device counts microseconds since its boot, the host's clock says when that was); orientation from
the board's own pitch and roll (its complementary filter), with yaw unknown, or none. Covariances follow
REP-145: the per-sample variances on the diagonal where a calibration record measured them, all zeros for
"unknown", and -1 in element 0 for "no such estimate".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hilstation.filters.params import ThermalParams
from hilstation.filters.thermal import thermal_offsets
from hilstation.units import G_MPS2, RAD_PER_DEG

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
DEG = RAD_PER_DEG
YAW_VARIANCE_RAD2 = 1e6  # the board has no heading: a variance no filter will trust (REP-145 has no "unknown axis")


@dataclass(frozen=True)
class Calibration:
    """What to subtract, in the sensors' units (deg/s, g), and the per-sample noise sigmas where measured
    (deg/s, g); None: not known. The orientation's sigmas depend on the filter that made each sample, not on
    the record alone: imu_series takes them per sample."""

    gyro_bias_dps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    accel_offset_g: tuple[float, float, float] = (0.0, 0.0, 0.0)
    applied: bool = False
    gyro_sigma_dps: tuple[float, float, float] | None = None
    accel_sigma_g: tuple[float, float, float] | None = None
    thermal: ThermalParams = field(default_factory=ThermalParams)  # enabled: bias(T), offset(T) as the board's


@dataclass(frozen=True)
class ImuSeries:
    """N measurements: stamps (N,) int64 ns since the Unix epoch; time_s (N,) device seconds since the
    first sample; gyro_rad_s and accel_m_s2 (N, 3); the board's roll and pitch (N, 2) rad, or None when no
    orientation is given; the orientation's covariance (N, 9) per message (the filter that made it may change
    within a capture), the rates' and accelerations' 3x3 as 9-tuples, row-major (REP-145)."""

    stamp_ns: I64
    time_s: F64
    gyro_rad_s: F64
    accel_m_s2: F64
    roll_pitch_rad: F64 | None
    orientation_cov: F64
    gyro_cov: tuple[float, ...]
    accel_cov: tuple[float, ...]
    temp_degc: F64
    sample_seq: I64


def device_stamps_ns(device_time_us: npt.NDArray[np.integer], host_ns: I64, new_boot: npt.NDArray[np.bool_]) -> I64:
    """Each sample's time on the device's clock, ns since the Unix epoch: within a boot, the boot's first
    sample's receive time plus the device time since it; a sample marked new_boot (N,) starts a new anchor."""
    t_us = np.asarray(device_time_us, dtype=np.int64)
    n = t_us.size
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.flatnonzero(new_boot)
    starts = np.union1d([0], starts).astype(np.int64)
    boot = np.searchsorted(starts, np.arange(n), side="right") - 1  # each sample's boot
    anchor = starts[boot]
    return np.asarray(host_ns[anchor] + (t_us - t_us[anchor]) * 1000, dtype=np.int64)


def _diag(values: tuple[float, ...] | None, scale: float) -> tuple[float, ...]:
    if values is None:
        return (0.0,) * 9  # REP-145: all zeros is "covariance unknown"
    v = [(s * scale) ** 2 for s in values]
    return (v[0], 0.0, 0.0, 0.0, v[1], 0.0, 0.0, 0.0, v[2])


def quaternion_xyzw(roll_rad: F64, pitch_rad: F64) -> F64:
    """(N, 4) x, y, z, w of the rotation roll about x, then pitch about y, yaw 0 (ZYX order)."""
    cr, sr = np.cos(roll_rad / 2), np.sin(roll_rad / 2)
    cp, sp = np.cos(pitch_rad / 2), np.sin(pitch_rad / 2)
    return np.stack([sr * cp, cr * sp, -sr * sp, cr * cp], axis=1)


def imu_series(  # noqa: PLR0917 (one column each of a capture's samples)
    gyro_raw: npt.NDArray[np.integer],
    accel_raw: npt.NDArray[np.integer],
    temp_degc: F64,
    board_pitch_deg: npt.NDArray[np.floating],
    board_roll_deg: npt.NDArray[np.floating],
    stamp_ns: I64,
    sample_seq: npt.NDArray[np.integer],
    gyro_lsb_per_dps: float,
    accel_lsb_per_g: float,
    cal: Calibration,
    *,
    orientation: bool,
    attitude_sigma_deg: F64 | None = None,
) -> ImuSeries:
    """The samples (N, 3) counts and (N,) columns as SI measurements. With cal.applied the bias and
    offsets are subtracted in the sensors' units first, as functions of the die temperature temp_degc (N,)
    when cal.thermal is enabled (the board's compensation, filters/thermal.py). attitude_sigma_deg: (N, 2) the
    stationary roll and pitch sigma (deg) of the filter that made each sample's orientation, NaN where not known
    (None: none known): its variances and yaw's YAW_VARIANCE_RAD2 on the diagonal, all zeros (unknown) where NaN."""
    gyro_dps = np.asarray(gyro_raw, dtype=np.float64) / gyro_lsb_per_dps
    accel_g = np.asarray(accel_raw, dtype=np.float64) / accel_lsb_per_g
    if cal.applied:
        gyro_dps -= np.asarray(cal.gyro_bias_dps)
        accel_g -= np.asarray(cal.accel_offset_g)
        gyro_tc, accel_tc, _ = thermal_offsets(cal.thermal, temp_degc)
        gyro_dps -= gyro_tc
        accel_g -= accel_tc
    t0 = stamp_ns[0] if stamp_ns.size else 0
    attitude = None
    n = np.asarray(stamp_ns).size
    orientation_cov = np.zeros((n, 9))
    if not orientation:
        orientation_cov[:, 0] = -1.0  # REP-145: no orientation estimate
    else:
        attitude = np.stack([board_roll_deg, board_pitch_deg], axis=1).astype(np.float64) * DEG
        if attitude_sigma_deg is not None:
            known = np.isfinite(attitude_sigma_deg).all(axis=1)
            variance = np.square(attitude_sigma_deg[known] * DEG)
            orientation_cov[known, 0], orientation_cov[known, 4] = variance[:, 0], variance[:, 1]
            orientation_cov[known, 8] = YAW_VARIANCE_RAD2
    return ImuSeries(
        stamp_ns=np.asarray(stamp_ns, dtype=np.int64),
        time_s=(np.asarray(stamp_ns, dtype=np.int64) - t0) / 1e9,
        gyro_rad_s=gyro_dps * DEG,
        accel_m_s2=accel_g * G_MPS2,
        roll_pitch_rad=attitude,
        orientation_cov=orientation_cov,
        gyro_cov=_diag(cal.gyro_sigma_dps, DEG),
        accel_cov=_diag(cal.accel_sigma_g, G_MPS2),
        temp_degc=np.asarray(temp_degc, dtype=np.float64),
        sample_seq=np.asarray(sample_seq, dtype=np.int64),
    )
