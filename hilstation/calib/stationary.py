"""Telling still from moving (pure): windowed variance against the sensor's own quiet noise floor."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Interval:
    start: int  # sample index, inclusive
    stop: int  # exclusive

    @property
    def length(self) -> int:
        return self.stop - self.start


def join(x: npt.NDArray[np.float64], spans: Sequence[tuple[int, int]]) -> npt.NDArray[np.float64]:
    """The rows of x (N, ...) inside the (start, stop) spans, one span after the other."""
    return np.concatenate([x[a:b] for a, b in spans])


def window_std(x: npt.ArrayLike, window: int) -> F64:
    """Std of non-overlapping windows of `window` samples, per window (shape (N // window, axes))."""
    a = np.asarray(x)
    flat = a.reshape(a.shape[0], -1)
    n = flat.shape[0] // window
    out = np.empty((n, flat.shape[1]))
    for j in range(flat.shape[1]):  # a column at a time: the deviations of all of them would be (N, axes)
        blocks = np.asarray(flat[: n * window, j], dtype=np.float64).reshape(n, window)
        out[:, j] = blocks.std(axis=1)
    return out


MOVING_GYRO_DPS = 1.0  # a window whose rate wanders by more than this is motion on any MEMS gyro
MOVING_ACCEL_G = 0.05


def static_windows(
    gyro_dps: npt.ArrayLike, accel_g: npt.ArrayLike, window: int, *, factor: float = 4.0, absolute: bool = True
) -> npt.NDArray[np.bool_]:
    """Per window: True when both sensors are as quiet as their quietest tenth (times `factor`).
    The noise floor is measured from the data itself (the 10th percentile of window stds per axis), so the
    same rule works for a noisy part and a good one; absolute limits (1 deg/s, 0.05 g of std) catch a
    record that moves all the time, whose quietest tenth is motion too (absolute=False when the scales are
    only nominal, as for a tumble record of an uncalibrated part).
    """
    return quiet_windows(window_std(gyro_dps, window), window_std(accel_g, window), factor=factor, absolute=absolute)


def sustained_motion(quiet: npt.NDArray[np.bool_]) -> npt.NDArray[np.bool_]:
    """Per window, motion: a loud window (not quiet) beside another loud one; an isolated loud window is a spike
    (an I2C glitch, a tap) and counts as still."""
    loud = ~np.asarray(quiet, dtype=np.bool_)
    return np.asarray(loud & (np.r_[loud[1:], False] | np.r_[False, loud[:-1]]), dtype=np.bool_)


def quiet_windows(
    gyro_std_dps: F64, accel_std_g: F64, *, factor: float = 4.0, absolute: bool = True
) -> npt.NDArray[np.bool_]:
    """static_windows from the window stds (shape (windows, axes) each), deg/s and g."""
    g, a = gyro_std_dps, accel_std_g
    quiet = np.ones(g.shape[0], dtype=bool)
    if absolute:
        quiet &= np.all(g <= MOVING_GYRO_DPS, axis=1) & np.all(a <= MOVING_ACCEL_G, axis=1)
    for s in (g, a):
        floor = np.percentile(s, 10, axis=0)
        quiet &= np.all(s <= factor * np.maximum(floor, 1e-12), axis=1)
    return quiet


def intervals_from_windows(mask: npt.NDArray[np.bool_], window: int, *, min_windows: int) -> list[Interval]:
    """Runs of consecutive True windows at least min_windows long, as sample intervals."""
    out = []
    start = None
    for i, flag in enumerate([*mask.tolist(), False]):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            if i - start >= min_windows:
                out.append(Interval(start * window, i * window))
            start = None
    return out
