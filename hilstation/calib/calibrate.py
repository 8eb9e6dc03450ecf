"""Everything `hilstation calibrate` estimates, from arrays in units (pure)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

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
from hilstation.calib.stationary import Interval, join, quiet_windows, sustained_motion, window_std
from hilstation.calib.thermal import NO_TEMPERATURE, ThermalFit, fit_thermal
from hilstation.units import G_MPS2

F64 = npt.NDArray[np.float64]
MIN_STATIONARY_S = 30.0
SETTLE_S = 2.0  # left out on each side of motion: the ring-down of a touch, the hand leaving the bench
MIN_SEGMENT_S = 10.0  # a still stretch shorter than this between motions adds little and may be settling
SAME_POSE_G = 0.03  # a still stretch whose mean acceleration differs more (about 1.7 deg) is another pose


@dataclass(frozen=True)
class Inputs:
    """A record as the sensors gave it: gyro_counts and accel_counts (N, 3) in LSB (any real dtype; int16
    from a capture), temperature degC (N,) or None, the sample period in s and the two scales.

    The arrays in units are made when asked (gyro_dps, accel_g: float64, exactly counts / scale) and not
    kept: a day at 100 Hz is 104 MB of int16 counts against 415 MB of float64 in units, so the figures are
    computed from one array in units at a time."""

    gyro_counts: npt.NDArray[Any]
    accel_counts: npt.NDArray[Any]
    temp_degc: F64 | None
    ts_s: float
    gyro_lsb_per_dps: float
    accel_lsb_per_g: float

    @classmethod
    def in_units(
        cls,
        gyro_dps: npt.ArrayLike,
        accel_g: npt.ArrayLike,
        temp_degc: F64 | None,
        ts_s: float,
        *,
        gyro_lsb_per_dps: float,
        accel_lsb_per_g: float,
    ) -> Inputs:
        """From rates in deg/s and specific force in g (N, 3) (the counts are them times the scales)."""
        gyro = np.asarray(gyro_dps, dtype=np.float64) * gyro_lsb_per_dps
        accel = np.asarray(accel_g, dtype=np.float64) * accel_lsb_per_g
        return cls(gyro, accel, temp_degc, ts_s, gyro_lsb_per_dps, accel_lsb_per_g)

    @property
    def n(self) -> int:
        """Samples in the record."""
        return int(self.gyro_counts.shape[0])

    @property
    def gyro_dps(self) -> F64:
        """Rates in deg/s, (N, 3) float64, made now."""
        return self.gyro_rows(0, self.n)

    @property
    def accel_g(self) -> F64:
        """Specific force in g, (N, 3) float64, made now."""
        return self.accel_rows(0, self.n)

    @property
    def accel_raw(self) -> F64:
        """Accelerometer counts as float64, (N, 3)."""
        return np.asarray(self.accel_counts, dtype=np.float64)

    def gyro_rows(self, start: int, stop: int) -> F64:
        """Rates in deg/s of samples start..stop, (stop - start, 3)."""
        return _scaled(self.gyro_counts[start:stop], self.gyro_lsb_per_dps)

    def accel_rows(self, start: int, stop: int) -> F64:
        """Specific force in g of samples start..stop, (stop - start, 3)."""
        return _scaled(self.accel_counts[start:stop], self.accel_lsb_per_g)

    def gyro_column(self, axis: int) -> F64:
        """One axis's rate in deg/s, (N,)."""
        return _scaled(self.gyro_counts[:, axis], self.gyro_lsb_per_dps)

    def accel_column(self, axis: int) -> F64:
        """One axis's specific force in g, (N,)."""
        return _scaled(self.accel_counts[:, axis], self.accel_lsb_per_g)


def _scaled(counts: npt.NDArray[Any], per_unit: float) -> F64:
    """counts / per_unit as a new float64 array (divided in place: one array made, not two)."""
    out = np.array(counts, dtype=np.float64)
    out /= per_unit
    return out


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
    # a column in units at a time (see Inputs)
    g = np.column_stack([window_std(inp.gyro_column(j), window)[:, 0] for j in range(3)])
    a = np.column_stack([window_std(inp.accel_column(j), window)[:, 0] for j in range(3)])
    return ~sustained_motion(quiet_windows(g, a)), window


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
    n = inp.n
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
            g = float(window_std(inp.gyro_rows(iv.start, iv.stop), window).max())
            excluded.append(Excluded(iv, f"moving (the gyro's 1 s std reached {g:.2f} deg/s)"))
        else:
            excluded.append(Excluded(iv, f"settling: {SETTLE_S:g} s beside motion"))
    return used, excluded


def _same_pose(inp: Inputs, used: list[Interval]) -> tuple[list[Interval], list[Excluded]]:
    """The stretches in the pose of the longest one; the others are another pose (a roll that did not come
    back): their gravity would step the accelerometer's figures."""
    ref = max(used, key=lambda i: i.length)
    ref_g = inp.accel_rows(ref.start, ref.stop).mean(axis=0)
    keep, other = [], []
    for iv in used:
        diff = float(np.max(np.abs(inp.accel_rows(iv.start, iv.stop).mean(axis=0) - ref_g)))
        if diff <= SAME_POSE_G:
            keep.append(iv)
        else:
            other.append(Excluded(iv, f"still, but in another pose: gravity differs by {diff:.3f} g from the main one"))
    return keep, other


def stationary(inp: Inputs, *, up: str = "+z") -> Stationary:
    """The stationary figures from every still stretch of the record's pose; refuses when there is too
    little of it. Motion is left out with a settling margin, and so is a stretch in another pose."""
    n = inp.n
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
    # one array in units at a time, each let go before the next is made (see Inputs)
    gyro_used = join_rows(inp.gyro_rows, spans)
    gyro = gyro_axes(gyro_used, inp.ts_s, inp.gyro_lsb_per_dps, _joined(spans))  # end to end: not copied again
    temp = None
    if inp.temp_degc is not None:
        temp = temperature_slope(gyro_used, join(inp.temp_degc, spans), inp.ts_s)
    del gyro_used
    accel_used = join_rows(inp.accel_rows, spans)
    accel_curves = allan_curves(accel_used, inp.ts_s, segments=_joined(spans))
    accel = [
        AccelAxis(a, float(accel_used[:, j].std(ddof=1)), accel_curves[j], fit_noise(accel_curves[j]))
        for j, a in enumerate("xyz")
    ]
    pitch_sigma, roll_sigma = tilt_sigma_deg(accel_used)
    offsets = single_position(accel_used, up)
    del accel_used
    return Stationary(
        gyro,
        accel,
        offsets,
        pitch_sigma,
        roll_sigma,
        temp,
        used,
        excluded,
        total * inp.ts_s,
    )


def join_rows(rows: Callable[[int, int], F64], spans: list[tuple[int, int]]) -> F64:
    """rows(start, stop) of every span one after the other, made span by span into one array."""
    first = rows(spans[0][0], spans[0][1])
    if len(spans) == 1:
        return first
    out = np.empty((sum(b - a for a, b in spans), *first.shape[1:]))
    out[: first.shape[0]] = first
    at = first.shape[0]
    for a, b in spans[1:]:
        out[at : at + b - a] = rows(a, b)
        at += b - a
    return out


def _joined(spans: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """Where each span lies in the joined array: the same lengths, one after the other from 0."""
    out, at = [], 0
    for a, b in spans:
        out.append((at, at + b - a))
        at += b - a
    return out


def thermal(inp: Inputs, st: Stationary) -> ThermalFit:
    """The thermal calibration (hilstation.calib.thermal) from the still samples the stationary figures used:
    motion, its settling margin and other poses left out as there. Refuses a record without temperature."""
    if inp.temp_degc is None:
        raise CalibrationRefused(NO_TEMPERATURE)
    spans = [(i.start, i.stop) for i in st.used]
    time_s = np.concatenate([np.arange(a, b, dtype=np.float64) for a, b in spans]) * inp.ts_s
    gyro, accel = join_rows(inp.gyro_rows, spans), join_rows(inp.accel_rows, spans)
    return fit_thermal(join(inp.temp_degc, spans), time_s, gyro, accel)


def tumble(inp: Inputs) -> MultiPosition:
    """The multi-position accelerometer fit of a tumble record."""
    poses = detect_poses(inp.gyro_dps, inp.accel_g, inp.ts_s)
    return multi_position(inp.accel_raw, poses, inp.accel_lsb_per_g)
