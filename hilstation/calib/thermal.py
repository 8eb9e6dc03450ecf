"""Thermal calibration (pure): the gyro bias and the accelerometer reading against die temperature, from the
still samples of a warm-up (docs/calibration-statistics.md, "Thermal calibration").

Per axis, a polynomial in d = T - T_ref of order 1, 2 or 3, chosen by cross-validation: the gyro's bias(T) =
b0 + c1 d + c2 d^2 + c3 d^3 (deg/s; b0 the bias at T_ref), the accelerometer's reading(T) - reading(T_ref) =
a1 d + a2 d^2 + a3 d^3 (g; the constant is gravity plus the offset, kept as `at_ref`). Heating and cooling are
fitted together (the midline between them); what the fit leaves per temperature bin and the gap between heating
and cooling are reported, and notes say where the run is not enough (range, ramp, holes, length).

Units: temperatures in degC, times in s, rates in deg/s, specific force in g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.special import stdtrit

from hilstation.calib.accel import CalibrationRefused
from hilstation.calib.allan import FITTED, FLICKER_AVAR, TERMS, NoiseFit, allan_curves, basis_of, weighted_nnls
from hilstation.calib.gyro import Z95, bin_structure

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
Bools = npt.NDArray[np.bool_]

ORDERS = (1, 2, 3)
BIN_DEGC = 0.25  # temperature bins: finer than a cubic's curvature over a degree, coarse enough for ~1 min each
CELL_S = 1.0  # samples are first averaged over 1 s cells: the temperature reading's noise (0.05 degC) averages out
RAMP_WINDOW_S = 60.0  # dT/dt is the least-squares slope over this window of cells
TURN_DEGC_PER_MIN = 0.1  # the direction turns when dT/dt passes this the other way (a hold keeps the direction)
MIN_RUN_S = 120.0  # a heating or cooling stretch shorter than this is the room's wander, not a turn
MIN_BIN_S = 2.0  # a bin holds at least this much of still samples (a 5 degC/min ramp still fills 0.25 degC bins)
MIN_POSITIONS = 8  # temperature bins (of either direction) for a fit whose order can be cross-validated
FOLDS = 5
ENOUGH_RANGE_DEGC = 10.0
MAX_RAMP_DEGC_PER_MIN = 2.0
MAX_HOLE_DEGC = 2.0
MIN_STILL_S = 600.0
MIN_OVERLAP_DEGC = 1.0  # heating and cooling must share this much of range for a gap (and a term for it)
SPIKE_SIGMAS = 8.0  # a sample this many robust sigmas from its second's median is a glitch (an I2C spike)
NO_TEMPERATURE = (
    "the capture holds no temperature (its source recorded none): a thermal calibration needs the die "
    "temperature of a warm-up run"
)


@dataclass(frozen=True)
class ThermalAxis:
    """One axis's fit. order: the polynomial's (1-3, chosen by cross-validation); at_ref: the midline at T_ref
    (gyro: the bias, deg/s; accel: the mean reading, g) and its 95% half-width; coeffs: c1 c2 c3 in unit/degC^k
    (zeros above the order) and their 95% half-widths; cv_rmse: the cross-validated error of orders 1, 2, 3 (unit);
    residuals: per bin (ThermalBins' order), the bin mean minus the midline (unit), so heating's lie above or
    below cooling's by the hysteresis; their rms and largest |.|; fit_p2p: the fitted curve's peak-to-peak over
    [T_min, T_max] and raw_p2p the bin means'; gap: mean(heating - cooling) of the residuals over the range both
    cover, gap_max the largest |heating - cooling| there (None: the directions do not overlap by 1 degC)."""

    axis: str
    order: int
    at_ref: float
    at_ref_ci95: float
    coeffs: tuple[float, float, float]
    coeffs_ci95: tuple[float, float, float]
    cv_rmse: tuple[float, float, float]
    residuals: tuple[float, ...]
    residual_rms: float
    residual_max: float
    fit_p2p: float
    raw_p2p: float
    gap: float | None
    gap_max: float | None

    @property
    def left_fraction(self) -> float:
        """The largest residual over the raw bins' peak-to-peak: what compensation leaves of the thermal swing
        (nan when the bins do not move at all)."""
        return self.residual_max / self.raw_p2p if self.raw_p2p > 0 else math.nan


@dataclass(frozen=True)
class ThermalSensor:
    """The three axes of one sensor and the unit of its values (deg/s or g)."""

    unit: str
    axes: tuple[ThermalAxis, ThermalAxis, ThermalAxis]


@dataclass(frozen=True)
class ThermalBins:
    """The temperature bins the fit was made on, (M,) each, by temperature, heating before cooling: the mean
    temperature (degC), the direction, the still samples in it, the mean rates (deg/s) and readings (g), (M, 3)."""

    temp_degc: tuple[float, ...]
    heating: tuple[bool, ...]
    n: tuple[int, ...]
    gyro_dps: tuple[tuple[float, float, float], ...]
    accel_g: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class ThermalFit:
    """A warm-up's thermal calibration: T_ref (the middle of the range, to 0.1 degC), the range the bins cover
    [T_min, T_max] (degC), the fastest 60 s ramp (degC/min), the still samples in the bins, whether the run is
    enough for the coefficients to be trusted (the notes say why not, and what else they found), per axis the
    gyro's and the accelerometer's fits, and the bins."""

    t_ref_degc: float
    t_min_degc: float
    t_max_degc: float
    range_degc: float
    ramp_max_degc_per_min: float
    samples: int
    enough: bool
    notes: tuple[str, ...]
    gyro: ThermalSensor
    accel: ThermalSensor
    bins: ThermalBins

    def at(self, axis: ThermalAxis, temp_degc: npt.ArrayLike) -> F64:
        """The axis's midline at temp_degc (any shape), the temperature clipped to [T_min, T_max] as a firmware
        applying it would (the fit does not extrapolate)."""
        t = np.clip(np.asarray(temp_degc, dtype=np.float64), self.t_min_degc, self.t_max_degc)
        return axis.at_ref + _poly(t - self.t_ref_degc, axis.coeffs)


def _poly(d: F64, coeffs: tuple[float, ...]) -> F64:
    """c1 d + c2 d^2 + c3 d^3 (no constant)."""
    out = np.zeros_like(d)
    for k, c in enumerate(coeffs, start=1):
        out += c * d**k
    return out


@dataclass(frozen=True)
class _Cells:
    """The still samples averaged over CELL_S cells of time (M cells from the first sample; empty ones where the
    record was cut): each sample's cell, the count, the mean temperature (nan: empty), the direction, and the 60 s
    slope of the temperature (degC/s; nan where fewer than half the window's cells hold samples)."""

    index: I64
    n: I64
    temp_degc: F64
    smooth_degc: F64  # the 60 s line's value at the cell: the reading's noise left out of the residuals' model
    heating: Bools
    slope_degc_per_s: F64
    cell_s: float


def _window_sums(v: F64, width: int) -> F64:
    """The sum of v over `width` cells centred on each (cut at the ends)."""
    m = v.size
    c = np.concatenate(([0.0], np.cumsum(v)))
    start = np.arange(m) - width // 2
    return np.asarray(c[np.clip(start + width, 0, m)] - c[np.clip(start, 0, m)], dtype=np.float64)


def _window_line(temp_degc: F64, present: Bools, width: int) -> tuple[F64, F64]:
    """The least-squares line of the cells' mean temperature against the cell number over `width` cells centred
    on each, from the cells with samples: its slope (degC per cell) and its value at the cell (degC); nan where
    fewer than half of the window's cells have samples."""
    x = np.arange(temp_degc.size, dtype=np.float64)
    w = present.astype(np.float64)
    mean = float(np.nanmean(temp_degc))
    y = np.where(present, temp_degc - mean, 0.0)
    s0, s1, s2 = (_window_sums(w * x**p, width) for p in (0, 1, 2))
    sy, sxy = _window_sums(w * y, width), _window_sums(w * x * y, width)
    den = s0 * s2 - s1 * s1
    ok = (s0 >= width / 2) & (den > 0)
    slope = np.where(ok, (s0 * sxy - s1 * sy) / np.where(ok, den, 1.0), np.nan)
    value = mean + (sy + slope * (s0 * x - s1)) / np.where(ok, s0, 1.0)
    return slope, value


def _directions(slope_per_min: F64, present: Bools, temp_degc: F64, min_run: int) -> Bools:
    """Heating (True) or cooling per cell: the sign of dT/dt with a dead band (a Schmitt trigger at
    +-TURN_DEGC_PER_MIN: a hold after a ramp keeps the ramp's direction, since the sensor is still settling
    towards it), then stretches shorter than min_run cells given to the one before (the room's wander)."""
    m = slope_per_min.size
    out = np.zeros(m, dtype=np.bool_)
    known = np.zeros(m, dtype=np.bool_)
    state: bool | None = None
    for i, s in enumerate(slope_per_min.tolist()):
        if s > TURN_DEGC_PER_MIN:
            state = True
        elif s < -TURN_DEGC_PER_MIN:
            state = False
        if state is not None:
            out[i], known[i] = state, True
    if not known.any():
        first, last = temp_degc[present][[0, -1]]
        return np.full(m, bool(last >= first))
    out[: int(np.argmax(known))] = out[int(np.argmax(known))]
    runs = _runs(out)
    for k, (_, a, b) in enumerate(runs):
        if b - a < min_run and len(runs) > 1:
            out[a:b] = out[a - 1] if k > 0 else runs[1][0]
    return _turns_at_corners(out, temp_degc, present, max(3, min_run // 2))


def _turns_at_corners(heating: Bools, temp_degc: F64, present: Bools, half: int) -> Bools:
    """The directions with each turn moved to the corner of the temperature: the trigger's centred window turns
    before the corner (its window already holds the ramp that follows), and a bin of the last ramp's samples
    given to the next direction would carry the wrong side of the gap. The corner: the knee of the best two-line
    fit (continuous, one knee) to the cells' temperature within `half` cells of the trigger's turn."""
    out = heating.copy()
    m = heating.size
    for c in (np.flatnonzero(np.diff(heating.astype(np.int8))) + 1).tolist():
        lo, hi = max(0, c - half), min(m, c + half)
        idx = np.arange(lo, hi)[present[lo:hi]]
        if idx.size < 8:
            continue
        x = idx.astype(np.float64)
        y = temp_degc[idx]
        best, corner = math.inf, c
        for knee in idx[3:-3].tolist():
            design = np.column_stack([np.ones_like(x), np.minimum(x - knee, 0.0), np.maximum(x - knee, 0.0)])
            r = y - design @ np.linalg.lstsq(design, y, rcond=None)[0]
            sse = float(r @ r)
            if sse < best:
                best, corner = sse, knee
        out[lo:corner] = heating[c - 1]
        out[corner:hi] = heating[c]
    return out


def _runs(flags: Bools) -> list[tuple[bool, int, int]]:
    """(value, start, stop) of each run of equal flags."""
    edges = np.flatnonzero(np.diff(flags.astype(np.int8))) + 1
    starts = np.concatenate(([0], edges)).tolist()
    stops = np.concatenate((edges, [flags.size])).tolist()
    return [(bool(flags[a]), a, b) for a, b in zip(starts, stops, strict=True)]


def _cell_index(time_s: F64, cell_s: float) -> I64:
    """Each sample's cell of cell_s from the first sample."""
    return np.asarray(np.floor((time_s - time_s[0]) / cell_s + 1e-9), dtype=np.int64)


def _spikes(index: I64, columns: F64) -> Bools:
    """The samples (N,) that one of the columns (N, C) puts more than SPIKE_SIGMAS robust sigmas from the median of
    its cell: glitches that a short bin's mean would carry whole (a 1,400 deg/s spike moves a 20 s bin's mean by
    0.7 deg/s). The sigma: 1.4826 times the median absolute deviation, at least the smallest deviation there is (a
    sensor quieter than its LSB has a median deviation of 0)."""
    starts = np.flatnonzero(np.r_[True, index[1:] != index[:-1]])  # index increases: a cell's samples lie together
    counts = np.diff(np.r_[starts, index.size])
    row = np.repeat(np.arange(starts.size), counts)
    col = np.arange(index.size) - np.repeat(starts, counts)
    middle = (np.arange(starts.size), (counts - 1) // 2)
    grid = np.empty((starts.size, int(counts.max())))
    out = np.zeros(index.size, dtype=np.bool_)
    for j in range(columns.shape[1]):
        y = columns[:, j]
        grid.fill(np.inf)  # a short cell's padding sorts after its samples
        grid[row, col] = y
        grid.sort(axis=1)
        dev = np.abs(y - grid[middle][row])
        nonzero = dev[dev > 0]
        sigma = max(1.4826 * float(np.median(dev)), float(nonzero.min()) if nonzero.size else 0.0)
        if sigma > 0:  # 0: the column never moves, and nothing stands out of it
            out |= dev > SPIKE_SIGMAS * sigma
    return out


def _cells(time_s: F64, temp_degc: F64, ts_s: float) -> _Cells:
    cell_s = max(CELL_S, ts_s)
    index = _cell_index(time_s, cell_s)
    m = int(index[-1]) + 1
    n = np.bincount(index, minlength=m).astype(np.int64)
    present = n > 0
    temp = np.full(m, np.nan)
    temp[present] = np.bincount(index, weights=temp_degc, minlength=m)[present] / n[present]
    width = max(3, round(RAMP_WINDOW_S / cell_s))
    slope, line = _window_line(temp, present, width)
    smooth = np.where(np.isfinite(line), line, temp)  # where the window is too empty: the cell's own mean
    heating = _directions(slope * 60.0 / cell_s, present, temp, max(1, round(MIN_RUN_S / cell_s)))
    return _Cells(index, n, temp, smooth, heating, slope / cell_s, cell_s)


@dataclass(frozen=True)
class _Bins:
    """The kept temperature bins (B of them): grid position (floor(T / BIN_DEGC)), direction, count, mean
    temperature, mean gyro and accel (B, 3); and each cell's bin (-1: none, an empty cell or a bin too small)."""

    position: I64
    heating: Bools
    n: I64
    temp_degc: F64
    gyro_dps: F64
    accel_g: F64
    of_cell: I64


def _bins(cells: _Cells, gyro_dps: F64, accel_g: F64, min_count: int, bin_degc: float) -> _Bins:
    present = cells.n > 0
    position = np.zeros(cells.n.size, dtype=np.int64)
    position[present] = np.floor(cells.temp_degc[present] / bin_degc).astype(np.int64)
    low = int(position[present].min())
    # one code per (position, direction): heating first at each position
    code = np.where(present, 2 * (position - low) + np.where(cells.heating, 0, 1), -1)
    codes = int(code.max()) + 1
    sample_code = code[cells.index]
    n = np.bincount(sample_code, minlength=codes)
    temp = np.bincount(code[present], weights=cells.n[present] * cells.temp_degc[present], minlength=codes)
    sums = [np.bincount(sample_code, weights=x[:, j], minlength=codes) for x in (gyro_dps, accel_g) for j in range(3)]
    kept = np.flatnonzero(n >= min_count)
    renumber = np.full(codes, -1, dtype=np.int64)
    renumber[kept] = np.arange(kept.size)
    nk = n[kept].astype(np.float64)
    return _Bins(
        position=kept // 2 + low,
        heating=kept % 2 == 0,
        n=n[kept].astype(np.int64),
        temp_degc=temp[kept] / nk,
        gyro_dps=np.column_stack([s[kept] / nk for s in sums[:3]]),
        accel_g=np.column_stack([s[kept] / nk for s in sums[3:]]),
        of_cell=np.where(present, renumber[np.maximum(code, 0)], -1),
    )


def _overlap(b: _Bins, bin_degc: float) -> I64:
    """The grid positions both directions have a bin at, when they span at least MIN_OVERLAP_DEGC (else none)."""
    common = np.intersect1d(b.position[b.heating], b.position[~b.heating])
    if common.size < 3 or (common[-1] - common[0] + 1) * bin_degc < MIN_OVERLAP_DEGC:
        return np.zeros(0, dtype=np.int64)
    return np.asarray(common, dtype=np.int64)


def _design(u: F64, order: int, sign: F64 | None) -> F64:
    """Columns 1, u .. u^order, and the half-gap's sign (+1/2 heating, -1/2 cooling) when fitted."""
    cols = [u**k for k in range(order + 1)]
    return np.column_stack(cols if sign is None else [*cols, sign])


def _wls(x: F64, y: F64, w: F64) -> F64:
    """Weighted least-squares coefficients (min-norm where x lacks rank)."""
    sw = np.sqrt(w)
    beta = np.linalg.lstsq(x * sw[:, None], y * sw, rcond=None)[0]
    return np.asarray(beta, dtype=np.float64)


def _folds(position: I64) -> tuple[I64, int]:
    """Each bin's fold (-1: never held out) and the number of folds: the distinct positions but the lowest and the
    highest, in turn by blocks of neighbours (interleaved over temperature, about four blocks a fold), so that every
    held-out bin is inside its training range. Blocks, not single positions: neighbouring bins share the slow noise
    of the minutes between them, and a held-out bin between two trained ones rewarded a curve that chased it (a
    line read as a parabola on 2 of 30 axes with single positions, on none with blocks)."""
    distinct = np.unique(position)
    inner = distinct[1:-1]
    k = min(FOLDS, inner.size)
    block = max(1, inner.size // (4 * k))
    fold_of = {int(p): (i // block) % k for i, p in enumerate(inner.tolist())}
    return np.array([fold_of.get(int(p), -1) for p in position.tolist()], dtype=np.int64), k


@dataclass(frozen=True)
class _AxisFit:
    order: int
    beta: F64  # in the scaled variable u = d / scale, (order + 1 [+ 1],)
    estimator: F64  # (columns, B): beta = estimator @ bin means
    cov_ls: F64  # the least-squares covariance of beta, scaled by the residuals' chi-square
    dof: int
    cv_rmse: tuple[float, float, float]


def _fit_axis(y: F64, n: I64, u: F64, sign: F64 | None, *, folds: I64, k: int, white_var: float) -> _AxisFit:
    """Order chosen by K-fold cross-validation (one-standard-error rule toward the lower order), then the
    weighted least-squares fit. Weights: a bin mean's variance is the white noise over its count plus a floor
    (the slow noise, the same for a bin of a minute as for a hold of ten), estimated from the cubic's residuals."""
    nf = n.astype(np.float64)
    x3 = _design(u, 3, sign)
    w0 = nf / nf.max()  # white noise alone: weights as the counts
    r0 = y - x3 @ _wls(x3, y, w0)
    floor = max(0.0, float(np.sum(r0**2 - white_var / nf)) / max(1, y.size - x3.shape[1]))
    var = white_var / nf + floor
    w = 1.0 / np.maximum(var, 1e-300)
    w = w / w.max()  # only their ratios matter (the covariance is scaled by the residuals)
    mse = np.zeros((len(ORDERS), k))
    for i, order in enumerate(ORDERS):
        xo = _design(u, order, sign)
        for f in range(k):
            test, train = folds == f, folds != f
            e = y[test] - xo[test] @ _wls(xo[train], y[train], w[train])
            mse[i, f] = float(np.sum(w[test] * e**2) / np.sum(w[test]))
    mean = mse.mean(axis=1)
    best = int(np.argmin(mean))
    se = float(mse[best].std(ddof=1) / math.sqrt(k)) if k > 1 else 0.0
    chosen = next(o for i, o in enumerate(ORDERS) if mean[i] <= mean[best] + se)
    x = _design(u, chosen, sign)
    sw = np.sqrt(w)
    pinv = np.linalg.pinv(x * sw[:, None])
    estimator = pinv * sw[None, :]
    beta = estimator @ y
    dof = max(1, y.size - x.shape[1])
    s2 = float(np.sum(w * (y - x @ beta) ** 2)) / dof
    cov = s2 * (pinv @ pinv.T)
    cv = np.sqrt(mean)
    return _AxisFit(chosen, beta, estimator, cov, dof, (float(cv[0]), float(cv[1]), float(cv[2])))


def _segments(time_s: F64, ts_s: float) -> list[tuple[int, int]]:
    """The runs of samples without a gap in time (motion cut out), as (start, stop)."""
    cuts = (np.flatnonzero(np.diff(time_s) > 1.5 * ts_s) + 1).tolist()
    starts, stops = [0, *cuts], [*cuts, time_s.size]
    return list(zip(starts, stops, strict=True))


def _away_from_turns(segments: list[tuple[int, int]], cells: _Cells) -> list[tuple[int, int]]:
    """The segments less RAMP_WINDOW_S / 2 on each side of every turn between heating and cooling: there the
    fitted half-gap switches in one step where the sensor's switches over a few degrees, and the residual's step
    would read as slow noise of the whole record."""
    turns = np.flatnonzero(np.diff(cells.heating.astype(np.int8))) + 1  # the first cell of the new direction
    if turns.size == 0:
        return segments
    margin = max(1, round(RAMP_WINDOW_S / 2 / cells.cell_s))
    near = np.zeros(cells.n.size, dtype=np.bool_)
    for c in turns.tolist():
        near[max(0, c - margin) : c + margin] = True
    keep = ~near[cells.index]
    out: list[tuple[int, int]] = []
    for a, b in segments:
        flags = keep[a:b]
        for value, start, stop in _runs(flags):
            if value and stop - start >= 2:
                out.append((a + start, a + stop))
    return out or segments


def _slow_noise(residual: F64, ts_s: float, segments: list[tuple[int, int]]) -> list[tuple[float, float]]:
    """Per column of residual (N, C): the flicker and rate random walk coefficients (B, K, in the unit per
    1 and per sqrt(s)) of the noise model fitted to its Allan curve (the joint weighted fit of
    hilstation.calib.allan, without the term intervals: only the values are needed here)."""
    curves = allan_curves(residual, ts_s, segments=segments)
    fitted = [TERMS.index(t) for t in FITTED]
    out = []
    for curve in curves:
        coef = np.zeros(len(TERMS))
        coef[fitted] = weighted_nnls(basis_of(curve.tau_s)[:, fitted], curve.adev**2, curve.edf)
        out.append((math.sqrt(max(0.0, coef[TERMS.index("B")])), math.sqrt(max(0.0, coef[TERMS.index("K")]))))
    return out


def _autocorrelation(a: F64) -> F64:
    """c[k] = sum_i a[i] a[i + k], k = 0 .. len(a) - 1, by FFT."""
    size = 1 << (2 * a.size - 1).bit_length()
    f = np.fft.rfft(a, size)
    return np.asarray(np.fft.irfft(f * np.conj(f), size)[: a.size], dtype=np.float64)


def _noise_variance(
    bin_weights: F64, bins: _Bins, cells: _Cells, *, white_var: float, slow: tuple[float, float]
) -> float:
    """The variance, under the noise model, of sum_i bin_weights[i] * (bin i's mean noise).

    White: white_var * sum w_i^2 / n_i, exact. The slow terms (flicker B, rate random walk K) through the cells, a
    cell's weight W its bin's weight times its share of the bin's samples: with Q(x) = 1/2 sum_ij x_i x_j D(|i - j|),
    D the structure function of cell means (the one temperature_slope uses, hilstation.calib.gyro.bin_structure),
    the variance is (sum W)^2 (R + Q(U)) - Q(W), U the plain mean's weights (each cell's share of all samples) and
    R the variance of the record's plain mean under the model, (2 ln 2 / pi) B^2 + K^2 T / 3 (what the bias
    interval takes: flicker's spectrum reaching about a decade below 1 / T, the walk about its start). Exact for
    weights that sum to 0, every coefficient but the constant: the slow noise's level cannot move a slope; for the
    constant, W = U + V with V summing to 0, and the cross term of U and V is -1/2 sum U_i V_j D as well."""
    white = white_var * float(np.sum(bin_weights**2 / bins.n))
    of_cell = bins.of_cell
    in_bin = of_cell >= 0
    cell_w = np.zeros(cells.n.size)
    cell_w[in_bin] = bin_weights[of_cell[in_bin]] * cells.n[in_bin] / bins.n[of_cell[in_bin]]
    b, k = slow
    model = NoiseFit({}, {"Q": 0.0, "N": 0.0, "B": b, "K": k, "R": 0.0}, 0.0, 0.0)
    d = bin_structure(np.arange(cell_w.size), cells.cell_s, model)

    def q(x: F64) -> float:
        return float(np.dot(d[1:], _autocorrelation(x)[1:]))

    total = float(cell_w.sum())
    level = 0.0
    if abs(total) > 1e-9:
        uniform = cells.n / float(cells.n.sum())
        span_s = cells.n.size * cells.cell_s
        level = total * total * (FLICKER_AVAR * b * b + k * k * span_s / 3.0 + q(uniform))
    return white + max(0.0, level - q(cell_w))


@dataclass(frozen=True)
class _Context:
    """What every axis's fit shares: the bins and cells, the scaled temperature u = (T - T_ref) / scale of each
    bin, the half-gap's sign per bin (None: no gap term), the positions both directions cover, T_ref (degC), a grid
    over [T_min, T_max] for the peak-to-peak, the sample period (s) and the segments (samples)."""

    bins: _Bins
    cells: _Cells
    u: F64
    scale_degc: float
    sign: F64 | None
    overlap: I64
    t_ref: float
    t_grid: F64
    ts_s: float
    segments: list[tuple[int, int]]


def _sensor(y_samples: F64, y_bins: F64, unit: str, ctx: _Context) -> ThermalSensor:
    """One sensor's three axes: y_samples (N, 3) the still samples, y_bins (B, 3) the bins' means."""
    bins, cells, u, scale_degc, sign, t_ref = ctx.bins, ctx.cells, ctx.u, ctx.scale_degc, ctx.sign, ctx.t_ref
    segments = ctx.segments
    folds, k = _folds(bins.position)
    white = [_white_variance(y_samples[:, j], segments) for j in range(3)]
    fits = [_fit_axis(y_bins[:, j], bins.n, u, sign, folds=folds, k=k, white_var=white[j]) for j in range(3)]
    # the residual noise, sample by sample, for the slow part of the intervals: the rate less the whole model
    # (the gap's term included: it is no noise), each sample at its cell's temperature and direction
    cell_u = np.where(cells.n > 0, (np.nan_to_num(cells.smooth_degc) - t_ref) / scale_degc, 0.0)
    cell_sign = None if sign is None else np.where(cells.heating, 0.5, -0.5)
    model_cells = np.column_stack([_design(cell_u, f.order, cell_sign) @ f.beta for f in fits])
    slow = _slow_noise(y_samples - model_cells[cells.index], ctx.ts_s, _away_from_turns(segments, cells))
    axes = []
    for j, (f, name) in enumerate(zip(fits, "xyz", strict=True)):
        half = []
        for col in range(f.order + 1):
            factor = scale_degc**col
            noise = _noise_variance(f.estimator[col], bins, cells, white_var=white[j], slow=slow[j])
            ls = float(stdtrit(f.dof, 0.975)) * math.sqrt(max(0.0, float(f.cov_ls[col, col])))
            half.append(max(ls, Z95 * math.sqrt(noise)) / factor)
        coeffs = [float(f.beta[c]) / scale_degc**c for c in range(1, f.order + 1)]
        pad = [0.0] * (3 - f.order)
        mid = float(f.beta[0]) + _poly(bins.temp_degc - t_ref, tuple(coeffs))
        residuals = y_bins[:, j] - mid
        curve = float(f.beta[0]) + _poly(ctx.t_grid - t_ref, tuple(coeffs))
        gap, gap_max = _gap(residuals, bins, ctx.overlap)
        axes.append(
            ThermalAxis(
                axis=name,
                order=f.order,
                at_ref=float(f.beta[0]),
                at_ref_ci95=half[0],
                coeffs=_three([*coeffs, *pad]),
                coeffs_ci95=_three([*half[1:], *pad]),
                cv_rmse=f.cv_rmse,
                residuals=tuple(residuals.tolist()),
                residual_rms=float(np.sqrt(np.mean(residuals**2))),
                residual_max=float(np.max(np.abs(residuals))),
                fit_p2p=float(np.ptp(curve)),
                raw_p2p=float(np.ptp(y_bins[:, j])),
                gap=gap,
                gap_max=gap_max,
            )
        )
    return ThermalSensor(unit, (axes[0], axes[1], axes[2]))


def _three(v: list[float]) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _white_variance(y: F64, segments: list[tuple[int, int]]) -> float:
    """The white noise's variance per sample from first differences inside the segments (half their mean square:
    slow noise and the thermal curve barely move a difference of one sample)."""
    diffs = [np.diff(y[a:b]) for a, b in segments if b - a >= 2]
    d = np.concatenate(diffs) if diffs else np.zeros(1)
    return float(np.mean(d * d) / 2.0)


def _gap(residuals: F64, bins: _Bins, overlap: I64) -> tuple[float | None, float | None]:
    """Heating less cooling over the positions both cover: the mean and the largest |.| (None, None: no overlap).
    The residuals, not the bin means, are compared, so that two bins' different mean temperatures inside one
    position do not count as a gap."""
    if overlap.size == 0:
        return None, None
    heat = {int(p): r for p, r, h in zip(bins.position, residuals, bins.heating, strict=True) if h}
    cool = {int(p): r for p, r, h in zip(bins.position, residuals, bins.heating, strict=True) if not h}
    diff = np.array([heat[int(p)] - cool[int(p)] for p in overlap.tolist()])
    return float(diff.mean()), float(np.max(np.abs(diff)))


def holes(position: I64, bin_degc: float) -> list[tuple[float, float]]:
    """The spans of temperature (degC, lo hi) wider than MAX_HOLE_DEGC between two bins with none between them;
    position: each bin's (or sample's) floor(T / bin_degc), any order, repeats allowed."""
    distinct = np.unique(position)
    out = []
    for a, b in zip(distinct[:-1].tolist(), distinct[1:].tolist(), strict=True):
        if (b - a - 1) * bin_degc > MAX_HOLE_DEGC:
            out.append(((a + 1) * bin_degc, b * bin_degc))
    return out


def _notes(
    *,
    range_degc: float,
    t_min: float,
    t_max: float,
    ramp: float | None,
    holes: list[tuple[float, float]],
    still_s: float,
    bins: _Bins,
    overlap: I64,
    spikes: int,
) -> tuple[list[str], bool]:
    """The guidance: what makes the run not enough (and `enough` False), then what else the reader should know."""
    short: list[str] = []
    if range_degc < ENOUGH_RANGE_DEGC:
        short.append(
            f"the temperature covered {range_degc:.1f} degC ({t_min:.1f} .. {t_max:.1f} degC), less than "
            f"{ENOUGH_RANGE_DEGC:g} degC: the coefficients hold only inside it and a curve is hardly told from a "
            "line there; warm the board from cold (a fridge, a thermal chamber) through 10 degC or more"
        )
    if ramp is not None and ramp > MAX_RAMP_DEGC_PER_MIN:
        short.append(
            f"the temperature changed by up to {ramp:.1f} degC/min (60 s windows), faster than "
            f"{MAX_RAMP_DEGC_PER_MIN:g} degC/min: the die sensor leads the MEMS structure, the bias lags its "
            "reading and heating and cooling disagree; ramp more slowly (1 degC/min or less)"
        )
    for lo, hi in holes:
        short.append(
            f"no still samples between {lo:.2f} and {hi:.2f} degC ({hi - lo:.1f} degC, more than "
            f"{MAX_HOLE_DEGC:g} degC): the fit bridges it unchecked; keep the board still through the whole ramp"
        )
    if still_s < MIN_STILL_S:
        short.append(
            f"only {still_s:.0f} s of still samples in the bins (less than {MIN_STILL_S / 60:g} min): the bins' "
            "means are noisy; ramp more slowly or for longer"
        )
    other: list[str] = []
    if spikes:
        other.append(
            f"{spikes} still sample{'s' if spikes > 1 else ''} left out as glitches (more than {SPIKE_SIGMAS:g} robust "
            "sigmas from the median of their second on an axis)"
        )
    if ramp is None:
        other.append("no 60 s window held enough still samples to measure the ramp")
    heat, cool = bool(bins.heating.any()), bool((~bins.heating).any())
    if heat != cool:
        other.append(
            f"{'heating' if heat else 'cooling'} only: the gap between heating and cooling (the bias's lag behind "
            "the die temperature) is not measured; a run that also "
            f"{'cools' if heat else 'heats'} through the range measures it"
        )
    elif overlap.size == 0:
        other.append(
            f"heating and cooling do not share {MIN_OVERLAP_DEGC:g} degC of range: the gap between them is not "
            "measured, and the midline is each direction's own curve where only one was seen"
        )
    return short + other, not short


def fit_thermal(
    temp_degc: npt.ArrayLike,
    time_s: npt.ArrayLike,
    gyro_dps: npt.ArrayLike,
    accel_g: npt.ArrayLike,
    *,
    bin_degc: float = BIN_DEGC,
) -> ThermalFit:
    """The thermal calibration of a warm-up's still samples: temp_degc (N,) the die temperature, time_s (N,) each
    sample's time (increasing; a jump where motion was cut out), gyro_dps and accel_g (N, 3).

    Raises CalibrationRefused for a temperature that is not finite or a range too small to fit (fewer than
    MIN_POSITIONS bins of bin_degc with at least MIN_BIN_S of samples each); a run that can be fitted but is not
    enough gets `enough` False and notes that say why and what would be."""
    temp = np.asarray(temp_degc, dtype=np.float64)
    t = np.asarray(time_s, dtype=np.float64)
    gyro = np.asarray(gyro_dps, dtype=np.float64)
    accel = np.asarray(accel_g, dtype=np.float64)
    n_samples = temp.shape[0]
    if temp.ndim != 1 or t.shape != temp.shape or gyro.shape != (n_samples, 3) or accel.shape != (n_samples, 3):
        raise ValueError("fit_thermal: temp_degc and time_s (N,), gyro_dps and accel_g (N, 3)")
    if n_samples < 2:
        raise CalibrationRefused("a thermal fit needs still samples; there are none")
    if not np.all(np.isfinite(temp)):
        raise CalibrationRefused(
            f"the temperature is not a number on {int(np.sum(~np.isfinite(temp)))} still samples: no thermal fit"
        )
    steps = np.diff(t)
    if np.any(steps <= 0):
        raise ValueError("fit_thermal: time_s must increase")
    ts_s = float(np.median(steps))
    spikes = _spikes(_cell_index(t, max(CELL_S, ts_s)), np.column_stack([gyro, accel]))
    if spikes.any():
        keep = ~spikes
        temp, t, gyro, accel = temp[keep], t[keep], gyro[keep], accel[keep]
    cells = _cells(t, temp, ts_s)
    bins = _bins(cells, gyro, accel, max(2, math.ceil(MIN_BIN_S / ts_s)), bin_degc)
    positions = np.unique(bins.position).size
    if positions < MIN_POSITIONS:
        lo, hi = float(temp.min()), float(temp.max())
        raise CalibrationRefused(
            f"the still samples' temperature covered {lo:.2f} .. {hi:.2f} degC: {positions} bins of {bin_degc:g} "
            f"degC with {MIN_BIN_S:g} s of samples each, fewer than the {MIN_POSITIONS} a thermal fit needs; warm "
            f"the board, still, through {ENOUGH_RANGE_DEGC:g} degC or more"
        )
    t_min, t_max = float(bins.temp_degc.min()), float(bins.temp_degc.max())
    t_ref = round((t_min + t_max) / 2, 1)
    scale = max((t_max - t_min) / 2, bin_degc)  # the fit is made in u = d / scale: columns of like size
    u = (bins.temp_degc - t_ref) / scale
    overlap = _overlap(bins, bin_degc)
    sign = np.where(bins.heating, 0.5, -0.5) if overlap.size else None
    ctx = _Context(
        bins=bins,
        cells=cells,
        u=u,
        scale_degc=scale,
        sign=sign,
        overlap=overlap,
        t_ref=t_ref,
        t_grid=np.linspace(t_min, t_max, 201),
        ts_s=ts_s,
        segments=_segments(t, ts_s),
    )
    gyro_fit = _sensor(gyro, bins.gyro_dps, "deg/s", ctx)
    accel_fit = _sensor(accel, bins.accel_g, "g", ctx)
    slopes = np.abs(cells.slope_degc_per_s[cells.n > 0]) * 60.0
    ramp = float(np.nanmax(slopes)) if np.any(np.isfinite(slopes)) else None
    samples = int(bins.n.sum())
    notes, enough = _notes(
        range_degc=t_max - t_min,
        t_min=t_min,
        t_max=t_max,
        ramp=ramp,
        holes=holes(bins.position, bin_degc),
        still_s=samples * ts_s,
        bins=bins,
        overlap=overlap,
        spikes=int(spikes.sum()),
    )
    return ThermalFit(
        t_ref_degc=t_ref,
        t_min_degc=t_min,
        t_max_degc=t_max,
        range_degc=t_max - t_min,
        ramp_max_degc_per_min=0.0 if ramp is None else ramp,
        samples=samples,
        enough=enough,
        notes=tuple(notes),
        gyro=gyro_fit,
        accel=accel_fit,
        bins=ThermalBins(
            temp_degc=tuple(bins.temp_degc.tolist()),
            heating=tuple(bool(h) for h in bins.heating.tolist()),
            n=tuple(int(c) for c in bins.n.tolist()),
            gyro_dps=tuple((float(r[0]), float(r[1]), float(r[2])) for r in bins.gyro_dps.tolist()),
            accel_g=tuple((float(r[0]), float(r[1]), float(r[2])) for r in bins.accel_g.tolist()),
        ),
    )
