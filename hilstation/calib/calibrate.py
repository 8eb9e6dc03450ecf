"""Everything `hilstation calibrate` estimates, from arrays in units (pure)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.calib.accel import (
    CalibrationRefused,
    MultiPosition,
    SinglePosition,
    detect_poses,
    multi_position,
    single_position,
    tilt_sigma_deg,
)
from hilstation.calib.allan import AllanCurve, NoiseFit, allan_curves, fit_noise
from hilstation.calib.gyro import GyroAxis, TempSlope, gyro_axes, temperature_slope
from hilstation.calib.stationary import Interval, join, static_windows, window_std

F64 = npt.NDArray[np.float64]
MIN_STATIONARY_S = 30.0
SETTLE_S = 2.0  # left out on each side of motion: the ring-down of a touch, the hand leaving the bench
MIN_SEGMENT_S = 10.0  # a still stretch shorter than this between motions adds little and may be settling
SAME_POSE_G = 0.03  # a still stretch whose mean acceleration differs more (about 1.7 deg) is another pose
G_MPS2 = 9.80665


@dataclass(frozen=True)
class Inputs:
    """A record in units: rates deg/s (N, 3), accelerations g (N, 3), temperature degC (N,) or None."""

    gyro_dps: F64
    accel_g: F64
    accel_raw: F64
    temp_degc: F64 | None
    ts_s: float
    gyro_lsb_per_dps: float
    accel_lsb_per_g: float


@dataclass(frozen=True)
class AccelAxis:
    axis: str
    sigma_g: float
    curve: AllanCurve
    fit: NoiseFit

    @property
    def vrw_mps_per_sqrt_h(self) -> float | None:
        n = self.fit.terms["N"].value
        return None if n is None else n * G_MPS2 * 60.0


@dataclass(frozen=True)
class Excluded:
    """A stretch of a stationary record left out, and why."""

    interval: Interval
    reason: str


@dataclass(frozen=True)
class Stationary:
    gyro: list[GyroAxis]
    accel: list[AccelAxis]
    accel_offsets: SinglePosition
    accel_pitch_sigma_deg: float
    accel_roll_sigma_deg: float
    temperature: TempSlope | None
    used: list[Interval]  # the still stretches of the pose, in order
    excluded: list[Excluded]
    duration_s: float  # of the used stretches together

    def used_samples(self, x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """The rows of a whole-record array (N, ...) that the figures were computed from, one after the other."""
        return join(x, [(i.start, i.stop) for i in self.used])


def motion_mask(inp: Inputs, window_s: float = 1.0) -> tuple[npt.NDArray[np.bool_], int]:
    """Per window, True where the board was still; isolated loud windows (spikes) count as still."""
    window = max(2, round(window_s / inp.ts_s))
    quiet = static_windows(inp.gyro_dps, inp.accel_g, window)
    loud = ~quiet
    sustained = loud & (np.r_[loud[1:], False] | np.r_[False, loud[:-1]])  # two loud windows in a row: motion
    return ~sustained, window


def _runs(labels: list[str]) -> list[tuple[str, int, int]]:
    """(label, first window, stop window) of each run of equal labels."""
    out: list[tuple[str, int, int]] = []
    for i, lab in enumerate(labels):
        if out and out[-1][0] == lab:
            out[-1] = (lab, out[-1][1], i + 1)
        else:
            out.append((lab, i, i + 1))
    return out


def still_segments(inp: Inputs) -> tuple[list[Interval], list[Excluded]]:
    """The still stretches of a record, and what was left out and why: motion, the settling margin of
    SETTLE_S around it, still stretches shorter than MIN_SEGMENT_S. Sample intervals; the last stretch
    runs to the end of the record (its partial window included)."""
    n = inp.gyro_dps.shape[0]
    still, window = motion_mask(inp)
    moving = ~still
    margin = max(1, math.ceil(SETTLE_S / (window * inp.ts_s)))
    near = moving.copy()
    for k in range(1, margin + 1):
        near[:-k] |= moving[k:]
        near[k:] |= moving[:-k]
    labels = ["moving" if m else "settling" if s else "still" for m, s in zip(moving, near, strict=True)]
    used: list[Interval] = []
    excluded: list[Excluded] = []
    n_windows = len(labels)
    for lab, w0, w1 in _runs(labels):
        iv = Interval(w0 * window, n if w1 == n_windows else w1 * window)
        seconds = iv.length * inp.ts_s
        if lab == "still" and seconds >= MIN_SEGMENT_S:
            used.append(iv)
        elif lab == "still":
            excluded.append(
                Excluded(iv, f"still for only {seconds:.0f} s between motions (less than {MIN_SEGMENT_S:g} s)")
            )
        elif lab == "moving":
            g = float(window_std(inp.gyro_dps[iv.start : iv.stop], window).max())
            excluded.append(Excluded(iv, f"moving (the gyro's 1 s std reached {g:.2f} deg/s)"))
        else:
            excluded.append(Excluded(iv, f"settling: {SETTLE_S:g} s beside motion"))
    return used, excluded


def _same_pose(inp: Inputs, used: list[Interval]) -> tuple[list[Interval], list[Excluded]]:
    """The stretches in the pose of the longest one; the others are another pose (a roll that did not come
    back): their gravity would step the accelerometer's figures."""
    ref = max(used, key=lambda i: i.length)
    ref_g = inp.accel_g[ref.start : ref.stop].mean(axis=0)
    keep, other = [], []
    for iv in used:
        diff = float(np.max(np.abs(inp.accel_g[iv.start : iv.stop].mean(axis=0) - ref_g)))
        if diff <= SAME_POSE_G:
            keep.append(iv)
        else:
            other.append(Excluded(iv, f"still, but in another pose: gravity differs by {diff:.3f} g from the main one"))
    return keep, other


def stationary(inp: Inputs, *, up: str = "+z") -> Stationary:
    """The stationary figures from every still stretch of the record's pose; refuses when there is too
    little of it. Motion is left out with a settling margin, and so is a stretch in another pose."""
    n = inp.gyro_dps.shape[0]
    duration = n * inp.ts_s
    if duration < MIN_STATIONARY_S:
        raise CalibrationRefused(
            f"the record is {duration:.1f} s long; stationary figures need at least "
            f"{MIN_STATIONARY_S:g} s (an hour for bias instability and rate random walk)"
        )
    used, excluded = still_segments(inp)
    if not used:
        raise CalibrationRefused(
            "the board moved throughout the record: not a stationary run (use --tumble for "
            "a multi-position accelerometer record)"
        )
    used, other = _same_pose(inp, used)
    excluded = sorted([*excluded, *other], key=lambda e: e.interval.start)
    total = sum(i.length for i in used)
    if total < 0.5 * n:
        raise CalibrationRefused(
            f"only {total * inp.ts_s:.0f} s of {duration:.0f} s are still in one pose (motion or another pose in "
            f"the rest): trim the record or use --tumble"
        )
    spans = [(i.start, i.stop) for i in used]
    gyro = gyro_axes(inp.gyro_dps, inp.ts_s, inp.gyro_lsb_per_dps, spans)
    accel_curves = allan_curves(inp.accel_g, inp.ts_s, segments=spans)
    accel_used = join(inp.accel_g, spans)
    accel = [
        AccelAxis(a, float(accel_used[:, j].std(ddof=1)), accel_curves[j], fit_noise(accel_curves[j]))
        for j, a in enumerate("xyz")
    ]
    pitch_sigma, roll_sigma = tilt_sigma_deg(accel_used)
    temp = None
    if inp.temp_degc is not None:
        temp = temperature_slope(join(inp.gyro_dps, spans), join(inp.temp_degc, spans), inp.ts_s)
    return Stationary(
        gyro,
        accel,
        single_position(accel_used, up),
        pitch_sigma,
        roll_sigma,
        temp,
        used,
        excluded,
        total * inp.ts_s,
    )


def tumble(inp: Inputs) -> MultiPosition:
    """The multi-position accelerometer fit of a tumble record."""
    poses = detect_poses(inp.gyro_dps, inp.accel_g, inp.ts_s)
    return multi_position(inp.accel_raw, poses, inp.accel_lsb_per_g)
