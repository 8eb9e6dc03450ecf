"""What a thermal compensation leaves on a run it was not fitted on (pure).

The still samples of the run, binned by die temperature (BIN_DEGC wide, heating and cooling apart: the
hysteresis between them is part of what is left) inside the compensation's range [t_min, t_max]; per axis the
bins' peak-to-peak of the rate (or reading) without compensation and with it, and what fraction of the first
the second is. The bins' means carry the run's slow noise too (bias instability over a bin's minute), so a
perfect compensation does not reach 0 %."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
BIN_DEGC = 1.0
MIN_BIN_S = 10.0  # a bin holds at least this much of still samples
SLOPE_WINDOW_S = 60.0  # the direction is the sign of dT/dt over this window
HOLD_DEGC_PER_MIN = 0.05  # slower than this is a hold: the direction before it goes on
AXES = ("x", "y", "z")


@dataclass(frozen=True)
class AxisLeft:
    """One axis: the bins' peak-to-peak without and with the compensation (deg/s or g)."""

    axis: str
    raw_p2p: float
    compensated_p2p: float

    @property
    def fraction(self) -> float:
        """compensated_p2p / raw_p2p (nan when the raw bins do not move)."""
        return self.compensated_p2p / self.raw_p2p if self.raw_p2p > 0 else float("nan")


@dataclass(frozen=True)
class ThermalCheck:
    """The bins' range (degC), their count and directions, the still samples in them, per axis of each sensor."""

    t_lo_degc: float
    t_hi_degc: float
    bins: int
    directions: tuple[str, ...]  # "heating", "cooling": those that have bins
    samples: int
    gyro: tuple[AxisLeft, AxisLeft, AxisLeft]
    accel: tuple[AxisLeft, AxisLeft, AxisLeft]


def directions(temp_degc: F64, ts_s: float) -> npt.NDArray[np.bool_]:
    """Heating (True) or cooling per sample (N,): the sign of the temperature's slope over SLOPE_WINDOW_S (of its
    running mean over the same window, so the reading's noise does not flip it), a hold keeping the direction
    before it (a hold at the start: heating)."""
    n = temp_degc.shape[0]
    half = max(1, round(SLOPE_WINDOW_S / 2 / ts_s))
    width = 2 * half + 1
    smooth = np.convolve(np.pad(temp_degc, half, mode="edge"), np.full(width, 1.0 / width), mode="valid")
    i = np.arange(n)
    ahead, behind = smooth[np.minimum(i + half, n - 1)], smooth[np.maximum(i - half, 0)]
    slope_per_min = (ahead - behind) / (2 * half * ts_s) * 60.0
    state = np.where(slope_per_min > HOLD_DEGC_PER_MIN, 1, np.where(slope_per_min < -HOLD_DEGC_PER_MIN, -1, 0))
    last_known = np.maximum.accumulate(np.where(state != 0, i, -1))
    return np.where(last_known >= 0, state[np.maximum(last_known, 0)] > 0, True)


def _p2p(means: F64) -> tuple[float, float, float]:
    p = np.nanmax(means, axis=0) - np.nanmin(means, axis=0)
    return float(p[0]), float(p[1]), float(p[2])


def check(
    temp_degc: npt.ArrayLike,
    raw_gyro_dps: npt.ArrayLike,
    compensated_gyro_dps: npt.ArrayLike,
    raw_accel_g: npt.ArrayLike,
    compensated_accel_g: npt.ArrayLike,
    *,
    t_min_degc: float,
    t_max_degc: float,
    ts_s: float,
    still: npt.ArrayLike | None = None,
) -> ThermalCheck:
    """temp_degc (N,); the four signals (N, 3) in deg/s and g; still (N,) bool: the samples to use (None: all).
    ValueError when no bin inside [t_min_degc, t_max_degc] holds MIN_BIN_S of still samples."""
    temp = np.asarray(temp_degc, dtype=np.float64)
    use = np.ones(temp.shape[0], dtype=np.bool_) if still is None else np.asarray(still, dtype=np.bool_)
    heating = directions(temp, ts_s)
    inside = use & (temp >= t_min_degc) & (temp <= t_max_degc)
    edges_lo = np.floor(t_min_degc / BIN_DEGC) * BIN_DEGC
    index = np.floor((temp - edges_lo) / BIN_DEGC).astype(np.int64) * 2 + (~heating).astype(np.int64)
    cells, member, counts = np.unique(index[inside], return_inverse=True, return_counts=True)
    full = counts * ts_s >= MIN_BIN_S  # per cell
    chosen = np.zeros(temp.shape[0], dtype=np.bool_)
    chosen[np.flatnonzero(inside)[full[member]]] = True
    remap = np.cumsum(full) - 1  # cell -> its index among the full ones
    member = remap[member[full[member]]]
    cells = cells[full]
    if cells.size == 0:
        raise ValueError(
            f"no {BIN_DEGC:g} degC bin inside {t_min_degc:.1f} .. {t_max_degc:.1f} degC holds {MIN_BIN_S:g} s of still "
            "samples: the run does not reach the calibrated range"
        )
    n_cells = np.bincount(member, minlength=cells.size).astype(np.float64)

    def means(signal: npt.ArrayLike) -> F64:
        s = np.asarray(signal, dtype=np.float64)[chosen]
        out = np.empty((cells.size, 3))
        for i in range(3):
            out[:, i] = np.bincount(member, weights=s[:, i], minlength=cells.size) / n_cells
        return out

    def axes(raw: npt.ArrayLike, comp: npt.ArrayLike) -> tuple[AxisLeft, AxisLeft, AxisLeft]:
        r, c = _p2p(means(raw)), _p2p(means(comp))
        x, y, z = (AxisLeft(AXES[i], r[i], c[i]) for i in range(3))
        return (x, y, z)

    temps = np.bincount(member, weights=temp[chosen], minlength=cells.size) / n_cells
    dirs = tuple(name for bit, name in ((0, "heating"), (1, "cooling")) if np.any(cells % 2 == bit))
    return ThermalCheck(
        float(temps.min()),
        float(temps.max()),
        int(cells.size),
        dirs,
        int(np.count_nonzero(chosen)),
        axes(raw_gyro_dps, compensated_gyro_dps),
        axes(raw_accel_g, compensated_accel_g),
    )
