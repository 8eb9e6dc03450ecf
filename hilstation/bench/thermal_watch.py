"""The live side of a thermal calibration run (no UI here): what a soak-and-warm run has covered so far, and whether
it is enough for the fit yet (hilstation.calib.thermal: the same limits, read from there).

Samples come in as they stream (die temperature, time, gyro and accelerometer), in windows that may overlap (a live
view's last seconds, read a few times a second); they are kept as one-second cells of sums, never as samples: a
day at 100 Hz is 86,400 cells of 15 numbers. From the cells:

- T now and dT/dt, the least-squares slope over the last RAMP_WINDOW_S (degC/min);
- still or moving, with calibrate's own motion test (hilstation.calib.stationary.quiet_windows on each second's
  std: the absolute limits MOVING_GYRO_DPS and MOVING_ACCEL_G and the quietest tenth's floor; two loud seconds in
  a row are motion, SETTLE_S beside it and still stretches shorter than MIN_SEGMENT_S are left out);
- the range the still seconds cover (the fit's BIN_DEGC bins with MIN_BIN_S each), its holes, the fastest 60 s
  ramp over still seconds and the still time; the coverage of the whole range seen in 1 degC bins;
- the verdict: enough, or what is missing (range < ENOUGH_RANGE_DEGC, a hole > MAX_HOLE_DEGC, a ramp faster than
  MAX_RAMP_DEGC_PER_MIN, still time < MIN_STILL_S): what the fit would say of a capture of the same stretch;
- ArduPilot's end-of-warm-up rule as a hint: no END_RISE_DEGC rise in the last END_WINDOW_S.

Units: temperatures in degC, times in s (device time), rates in deg/s, specific force in g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.calib.calibrate import MIN_SEGMENT_S, SETTLE_S
from hilstation.calib.stationary import quiet_windows, sustained_motion
from hilstation.calib.thermal import (
    BIN_DEGC,
    CELL_S,
    ENOUGH_RANGE_DEGC,
    MAX_HOLE_DEGC,
    MAX_RAMP_DEGC_PER_MIN,
    MIN_BIN_S,
    MIN_STILL_S,
    RAMP_WINDOW_S,
    holes,
)
from hilstation.durations import format_duration_s

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
Bools = npt.NDArray[np.bool_]

COVER_BIN_DEGC = 1.0  # the coverage row: one bin (a character) a degree
# ArduPilot's temperature calibration ends a warm-up when the temperature has not risen by END_RISE_DEGC in
# END_WINDOW_S: the board has reached what its box lets it reach
END_RISE_DEGC = 0.5
END_WINDOW_S = 600.0
MAX_CELLS = 24 * 3600  # one-second cells kept (a day, about 10 MB); past that the oldest go
RESTART_S = 1.0  # a window that ends this far before what was taken last: the board's clock started again
# the coverage row's shades by still seconds in a degree: none; less than the fit's bins need (MIN_BIN_S in each of
# the degree's bins); less than half, less than all of the degree's share of MIN_STILL_S over ENOUGH_RANGE_DEGC; more
SHADES = "·░▒▓█"
FULL_S_PER_DEGC = MIN_STILL_S / ENOUGH_RANGE_DEGC
SHADE_LIMITS_S = (0.0, MIN_BIN_S * COVER_BIN_DEGC / BIN_DEGC, FULL_S_PER_DEGC / 2, FULL_S_PER_DEGC)

# the columns of a cell's sums: temperature, gyro x y z, gyro squared, accel x y z, accel squared
_T, _G, _G2, _A, _A2 = 0, slice(1, 4), slice(4, 7), slice(7, 10), slice(10, 13)
_COLUMNS = 13


@dataclass(frozen=True)
class Coverage:
    """The range seen, in COVER_BIN_DEGC bins from lo_degc (a whole number of bins): the still seconds in each."""

    lo_degc: float
    still_s: tuple[float, ...]

    @property
    def hi_degc(self) -> float:
        """The upper edge of the last bin (degC)."""
        return self.lo_degc + COVER_BIN_DEGC * len(self.still_s)


@dataclass(frozen=True)
class WatchState:
    """What the watch makes of the cells so far. temp_degc: the newest complete second's mean (None: none yet);
    ramp_degc_per_min: the slope over the last RAMP_WINDOW_S (None: fewer than half its seconds); still: the board
    is still now (None: too little seen), for still_for_s (how long it has been still, or moving); watched_s: from
    the first second to the newest complete one. The fit's view of the still seconds: t_min_degc, t_max_degc,
    range_degc (the BIN_DEGC bins holding MIN_BIN_S each; None and 0 without any), still_s, ramp_max_degc_per_min (the
    fastest 60 s ramp over still seconds, None: none measured), holes ((lo, hi) degC, wider than MAX_HOLE_DEGC).
    coverage: the whole range seen. missing: why the run is not enough yet (empty: enough). ended: ArduPilot's end
    rule (no END_RISE_DEGC rise in the last END_WINDOW_S, after one rise at least)."""

    watched_s: float
    temp_degc: float | None
    ramp_degc_per_min: float | None
    still: bool | None
    still_for_s: float
    t_min_degc: float | None
    t_max_degc: float | None
    range_degc: float
    still_s: float
    ramp_max_degc_per_min: float | None
    holes: tuple[tuple[float, float], ...]
    coverage: Coverage
    missing: tuple[str, ...]
    ended: bool

    @property
    def enough(self) -> bool:
        """The run so far is what the fit calls enough."""
        return self.watched_s > 0 and not self.missing

    @property
    def hint(self) -> str | None:
        """ArduPilot's end rule in words, when it holds."""
        if not self.ended:
            return None
        return (
            f"no {END_RISE_DEGC:g} degC rise in the last {END_WINDOW_S / 60:g} min: the warm-up has ended "
            "(ArduPilot's rule)"
        )


EMPTY = WatchState(
    0.0, None, None, None, 0.0, None, None, 0.0, 0.0, None, (), Coverage(0.0, ()), ("no samples yet",), False
)


class ThermalWatch:
    """Takes the live samples incrementally (add) and says what they cover (state). Not thread-safe: one caller.

    after_s: the board's time (s) from which samples count (a recording's start: what came before is not in it);
    max_cells: the one-second cells kept, the oldest let go past it."""

    def __init__(self, *, after_s: float = -math.inf, max_cells: int = MAX_CELLS) -> None:
        self._max = max_cells
        self._cell = np.zeros(0, dtype=np.int64)  # each kept cell's number: floor(time / CELL_S)
        self._n = np.zeros(0, dtype=np.int64)
        self._sums = np.zeros((0, _COLUMNS))
        self._m = 0  # cells in use
        self._last_board_s = after_s  # the newest sample taken, on the board's clock
        self._offset_s = 0.0  # added to the board's clock: the time lost at each restart of it
        self._ended_done = 0  # cells the end rule has seen (complete ones only)
        self._rise_temp: float | None = None
        self._rise_s = 0.0
        self._rose = False

    @property
    def cells(self) -> int:
        """The one-second cells held."""
        return self._m

    def add(
        self, time_s: npt.ArrayLike, temp_degc: npt.ArrayLike, gyro_dps: npt.ArrayLike, accel_g: npt.ArrayLike
    ) -> int:
        """Take samples: time_s (N,) the board's time, increasing; temp_degc (N,); gyro_dps and accel_g (N, 3). A
        window may overlap the last one: only the samples after the newest taken are new. A window that ends well
        before it (RESTART_S) is a board whose clock started again: it carries on after what was taken. Samples whose
        temperature is not finite are left out. Returns how many were taken."""
        t = np.asarray(time_s, dtype=np.float64)
        temp = np.asarray(temp_degc, dtype=np.float64)
        gyro = np.asarray(gyro_dps, dtype=np.float64).reshape(-1, 3)
        accel = np.asarray(accel_g, dtype=np.float64).reshape(-1, 3)
        if not t.shape == temp.shape == (gyro.shape[0],) == (accel.shape[0],):
            raise ValueError("ThermalWatch.add: time_s and temp_degc (N,), gyro_dps and accel_g (N, 3)")
        if t.size == 0:
            return 0
        if float(t[-1]) < self._last_board_s - RESTART_S:
            step = float(np.median(np.diff(t))) if t.size > 1 else 0.0
            self._offset_s += self._last_board_s - float(t[0]) + step
            self._last_board_s = -math.inf
        take = (
            (t > self._last_board_s) & np.isfinite(temp) & np.all(np.isfinite(gyro), 1) & np.all(np.isfinite(accel), 1)
        )
        self._last_board_s = max(self._last_board_s, float(t[-1]))
        if not take.any():
            return 0
        t, temp, gyro, accel = t[take] + self._offset_s, temp[take], gyro[take], accel[take]
        cell = np.floor(t / CELL_S).astype(np.int64)
        numbers, inverse = np.unique(cell, return_inverse=True)
        columns = np.column_stack([temp, gyro, gyro * gyro, accel, accel * accel])
        sums = np.zeros((numbers.size, _COLUMNS))
        np.add.at(sums, inverse, columns)
        n = np.bincount(inverse, minlength=numbers.size).astype(np.int64)
        if self._m and numbers[0] == self._cell[self._m - 1]:  # the newest cell goes on filling
            self._n[self._m - 1] += n[0]
            self._sums[self._m - 1] += sums[0]
            numbers, n, sums = numbers[1:], n[1:], sums[1:]
        keep = numbers > (self._cell[self._m - 1] if self._m else -(2**62))  # never a cell before the newest
        self._append(numbers[keep], n[keep], sums[keep])
        self._end_rule()
        return int(take.sum())

    def _append(self, numbers: I64, n: I64, sums: F64) -> None:
        k = numbers.size
        if k == 0:
            return
        if self._m + k > self._max:  # the oldest go, half the room at once (a copy every half of max_cells)
            drop = min(self._m, self._m + k - self._max // 2)
            self._cell[: self._m - drop] = self._cell[drop : self._m]
            self._n[: self._m - drop] = self._n[drop : self._m]
            self._sums[: self._m - drop] = self._sums[drop : self._m]
            self._m -= drop
            self._ended_done = max(0, self._ended_done - drop)
            numbers, n, sums = numbers[-self._max :], n[-self._max :], sums[-self._max :]
            k = numbers.size
        if self._m + k > self._cell.size:
            size = min(self._max, max(2 * self._cell.size, self._m + k, 1024))
            self._cell = np.resize(self._cell, size)
            self._n = np.resize(self._n, size)
            grown = np.zeros((size, _COLUMNS))
            grown[: self._m] = self._sums[: self._m]
            self._sums = grown
        self._cell[self._m : self._m + k] = numbers
        self._n[self._m : self._m + k] = n
        self._sums[self._m : self._m + k] = sums
        self._m += k

    def _end_rule(self) -> None:
        """ArduPilot's rule over the cells completed since the last call (all but the newest, still filling)."""
        done = self._m - 1
        for i in range(self._ended_done, max(self._ended_done, done)):
            temp = float(self._sums[i, _T] / self._n[i])
            at_s = float(self._cell[i]) * CELL_S
            if self._rise_temp is None:
                self._rise_temp, self._rise_s = temp, at_s
            elif temp >= self._rise_temp + END_RISE_DEGC:
                self._rise_temp, self._rise_s, self._rose = temp, at_s, True
        self._ended_done = max(self._ended_done, done)

    def state(self) -> WatchState:
        """What the cells so far cover (see WatchState). The newest cell, still filling, counts once complete."""
        m = self._m - 1 if self._m > 1 else self._m  # the complete cells (the only one, at the very start)
        if m == 0:
            return EMPTY
        cell, n, sums = self._cell[:m], self._n[:m].astype(np.float64), self._sums[:m]
        temp = sums[:, _T] / n
        moving = _moving(n, sums)
        still = _still(cell, moving)
        now_still, run_s = _now(cell, moving)
        slope = _slopes(cell, temp)
        ramp_now = _trailing_slope(cell, temp)
        stats = _fit_view(temp, still, slope)
        coverage = _coverage(temp, still)
        ended = self._rose and (float(cell[-1]) * CELL_S - self._rise_s) >= END_WINDOW_S
        missing = _missing(stats)
        return WatchState(
            watched_s=float(cell[-1] - cell[0] + 1) * CELL_S,
            temp_degc=float(temp[-1]),
            ramp_degc_per_min=None if ramp_now is None else ramp_now * 60.0,
            still=now_still,
            still_for_s=run_s,
            t_min_degc=stats.t_min,
            t_max_degc=stats.t_max,
            range_degc=stats.range_degc,
            still_s=stats.still_s,
            ramp_max_degc_per_min=stats.ramp_max,
            holes=stats.holes,
            coverage=coverage,
            missing=missing,
            ended=ended,
        )


def _stds(n: F64, s: F64, s2: F64) -> F64:
    """Each cell's std per axis (the population's, as window_std's), from its sums."""
    mean = s / n[:, None]
    return np.asarray(np.sqrt(np.maximum(s2 / n[:, None] - mean * mean, 0.0)), dtype=np.float64)


def _moving(n: F64, sums: F64) -> Bools:
    """Per cell, motion: calibrate's test (hilstation.calib.calibrate.motion_mask) on one-second windows, two loud
    ones in a row (an isolated loud second is a spike, counted still)."""
    return sustained_motion(quiet_windows(_stds(n, sums[:, _G], sums[:, _G2]), _stds(n, sums[:, _A], sums[:, _A2])))


def _still(cell: I64, moving: Bools) -> Bools:
    """Per cell, still as the fit takes it: not moving, not within SETTLE_S of motion, in a still stretch of
    MIN_SEGMENT_S or more (hilstation.calib.calibrate.still_segments, in seconds of the board's time)."""
    near = np.zeros(cell.size, dtype=np.bool_)
    if moving.any():
        at = cell[moving]
        margin = math.ceil(SETTLE_S / CELL_S)
        left = np.searchsorted(at, cell - margin, side="left")
        right = np.searchsorted(at, cell + margin, side="right")
        near = right > left
    still = ~near
    out = still.copy()
    for value, start, stop in _runs(still):
        if value and (cell[stop - 1] - cell[start] + 1) * CELL_S < MIN_SEGMENT_S:
            out[start:stop] = False
    return out


def _runs(flags: Bools) -> list[tuple[bool, int, int]]:
    """(value, start, stop) of each run of equal flags."""
    edges = (np.flatnonzero(np.diff(flags.astype(np.int8))) + 1).tolist()
    starts, stops = [0, *edges], [*edges, flags.size]
    return [(bool(flags[a]), a, b) for a, b in zip(starts, stops, strict=True)]


def _now(cell: I64, moving: Bools) -> tuple[bool | None, float]:
    """Whether the board is still now (its newest complete second not moving) and for how long it has been so."""
    if cell.size < 2:
        return None, 0.0
    now = not bool(moving[-1])
    same = moving == (not now)
    start = int(np.flatnonzero(~same)[-1]) + 1 if (~same).any() else 0
    return now, float(cell[-1] - cell[start] + 1) * CELL_S


def _slopes(cell: I64, temp: F64) -> F64:
    """Each cell's dT/dt (degC/s): the least-squares line over RAMP_WINDOW_S centred on it, from the cells there; nan
    where fewer than half the window's seconds hold samples (the fit's rule)."""
    width = max(3, round(RAMP_WINDOW_S / CELL_S))
    x = (cell - cell[0]).astype(np.float64)
    y = temp - float(temp.mean())
    lo = np.searchsorted(cell, cell - width // 2, side="left")
    hi = np.searchsorted(cell, cell - width // 2 + width, side="left")

    def window(v: F64) -> F64:
        c = np.concatenate(([0.0], np.cumsum(v)))
        return np.asarray(c[hi] - c[lo], dtype=np.float64)

    s0, s1, s2 = window(np.ones_like(x)), window(x), window(x * x)
    sy, sxy = window(y), window(x * y)
    den = s0 * s2 - s1 * s1
    ok = (s0 >= width / 2) & (den > 0)
    return np.where(ok, (s0 * sxy - s1 * sy) / np.where(ok, den, 1.0), np.nan) / CELL_S


def _trailing_slope(cell: I64, temp: F64) -> float | None:
    """dT/dt now (degC/s): the least-squares line over the last RAMP_WINDOW_S of cells (None: fewer than half)."""
    width = max(3, round(RAMP_WINDOW_S / CELL_S))
    recent = cell > cell[-1] - width
    if int(recent.sum()) < width / 2:
        return None
    x = (cell[recent] - cell[-1]).astype(np.float64) * CELL_S
    return float(np.polyfit(x, temp[recent], 1)[0])


@dataclass(frozen=True)
class _FitView:
    t_min: float | None
    t_max: float | None
    range_degc: float
    still_s: float
    ramp_max: float | None
    holes: tuple[tuple[float, float], ...]


def _fit_view(temp: F64, still: Bools, slope: F64) -> _FitView:
    """The still seconds as the fit bins them: BIN_DEGC bins of MIN_BIN_S or more, their range, the holes between
    them wider than MAX_HOLE_DEGC, the still time in them and the fastest ramp (degC/min) over still seconds."""
    if not still.any():
        return _FitView(None, None, 0.0, 0.0, None, ())
    t = temp[still]
    position = np.floor(t / BIN_DEGC).astype(np.int64)
    low = int(position.min())
    seconds = np.bincount(position - low) * CELL_S
    kept = np.flatnonzero(seconds >= MIN_BIN_S) + low
    in_kept = np.isin(position, kept)
    if not in_kept.any():
        return _FitView(None, None, 0.0, 0.0, None, ())
    t_min, t_max = float(t[in_kept].min()), float(t[in_kept].max())
    gaps = tuple(holes(kept, BIN_DEGC))
    ramps = np.abs(slope[still][in_kept]) * 60.0
    ramp = float(np.nanmax(ramps)) if np.isfinite(ramps).any() else None
    return _FitView(t_min, t_max, t_max - t_min, float(in_kept.sum()) * CELL_S, ramp, gaps)


def _coverage(temp: F64, still: Bools) -> Coverage:
    """The still seconds in COVER_BIN_DEGC bins over the whole range seen (moving seconds included in the range)."""
    lo = math.floor(float(temp.min()) / COVER_BIN_DEGC)
    hi = math.floor(float(temp.max()) / COVER_BIN_DEGC)
    bins = np.floor(temp[still] / COVER_BIN_DEGC).astype(np.int64) - lo
    seconds = np.bincount(bins, minlength=hi - lo + 1) * CELL_S
    return Coverage(lo * COVER_BIN_DEGC, tuple(float(s) for s in seconds))


def _missing(v: _FitView) -> tuple[str, ...]:
    """Why the run is not enough yet, a short phrase each (the fit's limits)."""
    out = []
    if v.range_degc < ENOUGH_RANGE_DEGC:
        out.append(f"range {v.range_degc:.1f} of {ENOUGH_RANGE_DEGC:g} degC")
    out += [f"a hole {lo:.2f} .. {hi:.2f} degC (over {MAX_HOLE_DEGC:g})" for lo, hi in v.holes]
    if v.ramp_max is not None and v.ramp_max > MAX_RAMP_DEGC_PER_MIN:
        out.append(f"ramped {v.ramp_max:.1f} degC/min (over {MAX_RAMP_DEGC_PER_MIN:g})")
    if v.still_s < MIN_STILL_S:
        out.append(f"still {format_duration_s(v.still_s)} of {format_duration_s(MIN_STILL_S)}")
    return tuple(out)


def shade(still_s: float) -> int:
    """A coverage bin's shade, 0 (no still second) .. 4 (its share of MIN_STILL_S or more): an index into SHADES."""
    if still_s <= 0:
        return 0
    return sum(still_s >= limit for limit in SHADE_LIMITS_S[1:]) + 1


def coverage_row(coverage: Coverage, max_chars: int) -> tuple[str, float]:
    """The coverage as a row of SHADES characters, at most max_chars (neighbouring bins merged, their still
    seconds averaged, when there are more), and the degrees each character stands for."""
    seconds = np.asarray(coverage.still_s, dtype=np.float64)
    if seconds.size == 0 or max_chars < 1:
        return "", COVER_BIN_DEGC
    k = math.ceil(seconds.size / max_chars)
    padded = np.concatenate((seconds, np.full(-seconds.size % k, np.nan)))
    merged = np.nanmean(padded.reshape(-1, k), axis=1)
    return "".join(SHADES[shade(float(s))] for s in merged), COVER_BIN_DEGC * k


def shade_legend() -> str:
    """What each shade means, in still seconds per degree."""
    limits = SHADE_LIMITS_S
    parts = [f"{SHADES[0]} none"]
    parts += [f"{SHADES[i]} <{limits[i]:g} s" for i in range(1, len(limits))]
    parts.append(f"{SHADES[-1]} {limits[-1]:g} s+")
    return " ".join(parts) + " still a degC"
