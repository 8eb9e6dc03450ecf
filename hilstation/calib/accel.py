"""Accelerometer calibration (pure): single position, and six or more positions by least squares.

Units: g (1 g = 9.80665 m/s^2). Model of the multi-position fit (Tedaldi et al. 2014, IMU-TK):
a_true = T K (raw - b), with b the offset in counts, K = diag(k) the scales in g per count and T a
misalignment matrix (upper triangular, unit diagonal, three small angles), fitted so that every static
pose reads |a_true| = 1 g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.calib.stationary import Interval, intervals_from_windows, static_windows
from hilstation.errors import HilstationError

F64 = npt.NDArray[np.float64]
UP_AXES = {"+x": (0, 1.0), "-x": (0, -1.0), "+y": (1, 1.0), "-y": (1, -1.0), "+z": (2, 1.0), "-z": (2, -1.0)}


class CalibrationRefused(HilstationError):  # noqa: N818 - the user reads "calibration refused: <reason>"
    """The data cannot support the figure asked for; the message says why and what would."""

    exit_code = 2


@dataclass(frozen=True)
class SinglePosition:
    up: str
    offset_g: tuple[float, float, float]
    note: str = "assumes the board is level with the stated axis exactly up; a tilt shows up as offset"


def single_position(accel_g: npt.ArrayLike, up: str) -> SinglePosition:
    """Offsets from one pose: mean minus 1 g along the axis the user says points up."""
    if up not in UP_AXES:
        raise CalibrationRefused(f"--up must be one of {', '.join(UP_AXES)}, got {up!r}")
    mean = np.asarray(accel_g, dtype=np.float64).mean(axis=0)
    axis, sign = UP_AXES[up]
    expected = np.zeros(3)
    expected[axis] = sign
    off = mean - expected
    return SinglePosition(up, (float(off[0]), float(off[1]), float(off[2])))


@dataclass(frozen=True)
class MultiPosition:
    offset_g: tuple[float, float, float]  # b expressed in g with the nominal scale
    scale_error: tuple[float, float, float]  # sensitivity (counts per g) / nominal - 1: +0.02 reads 2 % high
    misalignment_deg: tuple[float, float, float] | None  # the three angles of T; None when the poses cannot tell
    poses: int
    residual_rms_mg: float
    residual_max_mg: float
    residuals_mg: tuple[float, ...]  # |a_true| - 1 g per pose
    residual_before_rms_mg: float  # with nominal scale and no offset, for comparison
    intervals: tuple[Interval, ...]
    # standard errors from the fit's Jacobian and the residuals (or the poses' own noise, when the fit has no
    # residual degrees of freedom): g, 1, deg
    offset_se_g: tuple[float, float, float]
    scale_se: tuple[float, float, float]
    misalignment_se_deg: tuple[float, float, float] | None
    condition: float  # of the Jacobian in g, relative scale and radians: large = poorly posed
    notes: tuple[str, ...]


def detect_poses(
    gyro_dps: npt.ArrayLike, accel_g: npt.ArrayLike, ts_s: float, *, window_s: float = 1.0, min_pose_s: float = 2.0
) -> list[Interval]:
    """Static intervals of a tumble record: runs of quiet windows at least min_pose_s long."""
    window = max(2, round(window_s / ts_s))
    mask = static_windows(gyro_dps, accel_g, window, absolute=False)  # a tumble has many quiet windows
    return intervals_from_windows(mask, window, min_windows=max(1, math.ceil(min_pose_s / window_s)))


def _coverage_problem(directions: F64) -> str | None:
    """Why these gravity directions (unit vectors, one per pose) cannot pin down offset and scale per axis."""
    missing = [f"{'+-'[s < 0]}{'xyz'[a]}" for a in range(3) for s in (1, -1) if not np.any(s * directions[:, a] > 0.5)]
    if missing:
        return (
            f"no pose with {', '.join(missing)} up (within 60 deg): offset and scale of "
            f"{', '.join(sorted({m[1] for m in missing}))} cannot be told apart; add those poses"
        )
    return None


UNDETERMINED = 1e-3  # a direction of the parameters whose singular value is below this share of the largest
MISALIGNMENT_NOT_DETERMINED = (
    "misalignment not determined by these poses: with gravity along one axis in every pose it changes |a| only "
    "to second order (the fit's Jacobian has no rank for it); add poses with gravity between two axes (the "
    "board on an edge, 45 degrees between faces), or tumble through 24 poses"
)


def _model(means: F64, p: F64) -> F64:
    b, k = p[:3], p[3:6]
    a1, a2, a3 = p[6:9] if p.size == 9 else (0.0, 0.0, 0.0)
    t = np.array([[1.0, -a1, a2], [0.0, 1.0, -a3], [0.0, 0.0, 1.0]])
    return np.asarray(((means - b) * k) @ t.T, dtype=np.float64)


def _residual(means: F64, p: F64) -> F64:
    return np.asarray(np.linalg.norm(_model(means, p), axis=1) - 1.0, dtype=np.float64)


def _fit(means: F64, nominal_lsb_per_g: float, with_angles: bool) -> tuple[F64, F64]:
    """Least squares of |a| = 1 g; the parameters and the Jacobian in natural units (columns: offsets per g,
    scales per relative change, angles per radian)."""
    k0 = 1.0 / nominal_lsb_per_g
    p0 = np.array([0.0, 0.0, 0.0, k0, k0, k0] + ([0.0, 0.0, 0.0] if with_angles else []))
    scale = np.array([nominal_lsb_per_g * 0.01] * 3 + [k0 * 0.01] * 3 + ([1e-3] * 3 if with_angles else []))
    # scipy.optimize (a third of a second to import) only where poses are fitted, not in every calibration
    from scipy.optimize import least_squares  # noqa: PLC0415

    fit = least_squares(lambda p: _residual(means, p), p0, x_scale=scale)
    natural = np.array([nominal_lsb_per_g] * 3 + [k0] * 3 + ([1.0] * 3 if with_angles else []))
    return np.asarray(fit.x, dtype=np.float64), np.asarray(fit.jac, dtype=np.float64) * natural


def _undetermined(jac: F64) -> tuple[npt.NDArray[np.bool_], float]:
    """Per parameter: does it lie mostly in directions the poses do not determine (singular values below
    UNDETERMINED x the largest, or missing because there are fewer poses than parameters)? And the
    Jacobian's condition number."""
    _, sv, vt = np.linalg.svd(jac, full_matrices=True)
    strength = np.zeros(vt.shape[0])
    strength[: sv.size] = sv
    weak = strength < UNDETERMINED * strength.max()
    condition = float(sv.max() / sv.min()) if sv.min() > 0 else math.inf
    return np.asarray(np.sum(vt[weak] ** 2, axis=0) > 0.5, dtype=np.bool_), condition


def _standard_errors(jac: F64, residual: F64, pose_noise_g: float) -> F64:
    """sigma^2 (J^T J)^-1 on the diagonal, sigma from the residuals when they have degrees of freedom, never
    below the poses' own noise."""
    dof = residual.size - jac.shape[1]
    sigma = pose_noise_g
    if dof > 0:
        sigma = max(sigma, math.sqrt(float(np.dot(residual, residual)) / dof))
    cov = sigma * sigma * np.linalg.pinv(jac.T @ jac)
    return np.asarray(np.sqrt(np.maximum(np.diag(cov), 0.0)), dtype=np.float64)


def multi_position(accel_raw: npt.ArrayLike, intervals: list[Interval], nominal_lsb_per_g: float) -> MultiPosition:
    """Fit offsets, scales and misalignment to the static poses of a tumble record; withhold what the pose
    set cannot determine (its Jacobian's rank and conditioning), with standard errors for the rest."""
    raw = np.asarray(accel_raw, dtype=np.float64)
    if len(intervals) < 6:
        raise CalibrationRefused(
            f"found {len(intervals)} static poses, need at least 6 (each axis up and down); "
            "hold the board still for a few seconds in each pose"
        )
    means = np.array([raw[iv.start : iv.stop].mean(axis=0) for iv in intervals])
    directions = means / np.linalg.norm(means, axis=1, keepdims=True)
    problem = _coverage_problem(directions)
    if problem:
        raise CalibrationRefused(problem)
    # each pose mean's own noise in |a|, g: the spread of the pose's samples over the square root of their count
    k0 = 1.0 / nominal_lsb_per_g
    pose_noise = float(
        np.median(
            [np.linalg.norm(raw[iv.start : iv.stop] * k0, axis=1).std() / math.sqrt(iv.length) for iv in intervals]
        )
    )
    notes: list[str] = []
    p, jac = _fit(means, nominal_lsb_per_g, with_angles=True)
    undetermined, condition = _undetermined(jac)
    with_angles = not np.any(undetermined[6:])
    if not with_angles:
        notes.append(MISALIGNMENT_NOT_DETERMINED)
        p, jac = _fit(means, nominal_lsb_per_g, with_angles=False)
        undetermined, condition = _undetermined(jac)
    if np.any(undetermined[:6]):
        raise CalibrationRefused(
            "these poses cannot tell offsets from scales apart (the fit's Jacobian has no rank for them); "
            "add poses with each axis up and down"
        )
    res = _residual(means, p)
    se = _standard_errors(jac, res, pose_noise)
    res_mg = res * 1000.0
    before = (np.linalg.norm(means * k0, axis=1) - 1.0) * 1000.0
    b, k = p[:3], p[3:6]
    scale_error = 1.0 / (k * nominal_lsb_per_g) - 1.0
    return MultiPosition(
        offset_g=_vec(b / nominal_lsb_per_g),
        scale_error=_vec(scale_error),
        misalignment_deg=_vec(np.degrees(p[6:9])) if with_angles else None,
        poses=len(intervals),
        residual_rms_mg=float(np.sqrt(np.mean(res_mg**2))),
        residual_max_mg=float(np.max(np.abs(res_mg))),
        residuals_mg=tuple(float(v) for v in res_mg),
        residual_before_rms_mg=float(np.sqrt(np.mean(before**2))),
        intervals=tuple(intervals),
        offset_se_g=_vec(se[:3]),
        scale_se=_vec(se[3:6] * (1 + scale_error) ** 2),  # d(1/k - 1) / d(k/k0) = -(k0/k)^2
        misalignment_se_deg=_vec(np.degrees(se[6:9])) if with_angles else None,
        condition=condition,
        notes=tuple(notes),
    )


def _vec(v: npt.ArrayLike) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=np.float64)
    return (float(a[0]), float(a[1]), float(a[2]))


def tilt_sigma_deg(accel_g: npt.ArrayLike) -> tuple[float, float]:
    """(pitch sigma, roll sigma) in degrees from the accelerometer alone (the paper's 0.787 deg figure)."""
    a = np.asarray(accel_g, dtype=np.float64)
    pitch = np.degrees(np.arctan2(-a[:, 0], np.hypot(a[:, 1], a[:, 2])))
    roll = np.degrees(np.arctan2(a[:, 1], a[:, 2]))
    return float(pitch.std(ddof=1)), float(roll.std(ddof=1))
