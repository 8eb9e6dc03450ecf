"""The stationary sigma of every combination of the grid, streamed over the record chunk by chunk (pure).

For each chunk of CHUNK_SAMPLES samples every gyro and accelerometer pre-filter variant is computed once
(streaming medians and averages carry their windows from chunk to chunk), then for each fusion setting
every variant goes through its path (the filter state carried too). What is kept are sums: per variant the
sum and the sum of squares of its path's output, and per (gyro variant, accelerometer variant) pair the sum
of products, from one matrix product per chunk. The variance of every sum of two paths follows from them.
Memory is bounded by the chunk and the grid's size, not by the record's length: a day-long record needs
no more than an hour. Every path output is taken about the first chunk's mean of that output, so that the
sums do not lose digits to a large mean.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hilstation.filters import CausalAverage, CausalMedian, recursive
from hilstation.filters.params import ITG3200_TEMP_LSB_PER_DEGC, ITG3200_TEMP_OFFSET_DEGC, FilterParams, ThermalParams
from hilstation.filters.thermal import ThermalCompensation
from hilstation.filters.tilt import accel_angle_deg
from hilstation.filters.window_sums import compile_kernel, window_sums
from hilstation.tune.fusion import PathFilter

F64 = npt.NDArray[np.float64]
CHUNK_SAMPLES = 1 << 14  # 16,384: 8-16 k samples measured fastest (the per-block arrays stay in cache)
AXES = ("pitch", "roll")  # pitch fuses gyro Y with the accelerometer pitch, roll gyro X with the roll


def compile_kernels() -> None:
    """Compile (or load from numba's disk cache) the kernels a search runs on: the paths' recursions and the
    window sums. Before a fork, so that the workers inherit them."""
    recursive.compile_kernels()
    compile_kernel()


@dataclass(frozen=True)
class Scales:
    """What turns counts into the chain's units: scales, the calibration subtracted, the sample period."""

    gyro_lsb_per_dps: float
    accel_lsb_per_g: float
    gyro_bias_dps: tuple[float, float, float]
    accel_offset_g: tuple[float, float, float]
    ts_s: float
    # the board's thermal compensation (off: the bias and offsets above are constants) and the die
    # temperature's counts it reads (LSB/degC, degC at raw 0)
    thermal: ThermalParams = field(default_factory=ThermalParams)
    temp_lsb_per_degc: float = ITG3200_TEMP_LSB_PER_DEGC
    temp_offset_degc: float = ITG3200_TEMP_OFFSET_DEGC

    def compensation(self) -> ThermalCompensation:
        """The chain's thermal stage for these scales."""
        return ThermalCompensation(
            FilterParams(
                thermal=self.thermal, temp_lsb_per_degc=self.temp_lsb_per_degc, temp_offset_degc=self.temp_offset_degc
            )
        )


@dataclass(frozen=True)
class Signals:
    """One block's pre-filtered signals on one axis, in the chain's units: the gyro rate after each median
    (M, B) deg/s, not yet averaged (the average is linear and commutes with the fusion's paths, so it is
    applied to their outputs), and the accelerometer angle of every (median, average) variant (A, B) deg."""

    gyro_median_rate: F64
    accel_angle: F64


GYRO_COLUMN = {"pitch": 1, "roll": 0}


class Prefilters:
    """One axis of the streamed record: the gyro rate after each median, and the accelerometer angle after
    each (median, average), with the chain's float32 arithmetic for the angle (it is not linear in the
    counts). Each angle is taken about a reference (its first block's mean): the accelerometer path starts
    at rest on its first input and has unit gain at rest, so its output moves by the same constant, and the
    sums that follow keep their digits."""

    def __init__(self, axis: str, gyro_medians: Sequence[int], accel_keys: Sequence[tuple[int, int]], sc: Scales):
        self.axis = axis
        self.gyro_medians = list(gyro_medians)
        self.accel_keys = list(accel_keys)
        self._gyro_median = {m: CausalMedian(m) for m in self.gyro_medians}
        self._accel_median = {m: CausalMedian(m) for m in sorted({m for m, _ in accel_keys})}
        self._accel_avg = {k: CausalAverage(k[1]) for k in accel_keys}
        column = GYRO_COLUMN[axis]
        self._column = column
        self._scale_g = float(np.float32(sc.gyro_lsb_per_dps))
        self._scale_a = np.float32(sc.accel_lsb_per_g)
        self._bias = float(np.float32(sc.gyro_bias_dps[column]))
        self._offset = np.asarray(sc.accel_offset_g, dtype=np.float32)
        self._thermal = sc.compensation()
        self.angle_ref: F64 | None = None

    def __call__(
        self,
        gyro_raw: npt.NDArray[np.int64],
        accel_raw: npt.NDArray[np.int64],
        temp_raw: npt.NDArray[np.int64] | None = None,
    ) -> Signals:
        """One block (B, 3) each -> its signals on this axis. temp_raw (B,): the die temperature's counts, needed
        with thermal compensation, which is subtracted as the chain does (the gyro's before the average: the
        temperature moves far less than a degree over a window, so where it is subtracted does not matter)."""
        n = gyro_raw.shape[0]
        gyro_tc = accel_tc = None
        if self._thermal.enable:
            if temp_raw is None:
                raise ValueError("thermal compensation is on: the stationary sigma needs the die temperature")
            gyro_tc, accel_tc, _ = self._thermal.offsets(temp_raw)
        rates = np.empty((len(self.gyro_medians), n))
        gyro = gyro_raw[:, self._column]
        for i, m in enumerate(self.gyro_medians):
            np.subtract(self._gyro_median[m].process(gyro) / self._scale_g, self._bias, out=rates[i])
            if gyro_tc is not None:
                rates[i] -= gyro_tc[:, self._column]
        angles = np.empty((len(self.accel_keys), n))
        med_a = {m: f.process(accel_raw) for m, f in self._accel_median.items()}
        for j, key in enumerate(self.accel_keys):
            acc_g = (self._accel_avg[key].process(med_a[key[0]]) / self._scale_a - self._offset).astype(np.float32)
            if accel_tc is not None:
                acc_g -= accel_tc
            angles[j] = accel_angle_deg(acc_g, self.axis)
        if self.angle_ref is None:
            self.angle_ref = angles.mean(axis=1)
        angles -= self.angle_ref[:, None]
        return Signals(rates, angles)


class _Setting:
    """One setting's paths on one axis, streamed: the sums of every gyro variant's and every accelerometer
    variant's path output, and of every pair's products.

    The firmware averages the rate and then filters it; both are linear and time-invariant, so each median's
    rate is filtered once and the average is taken of the output: the running sum of the last q outputs,
    q = 1 .. the longest average, gives every average length in turn, and each enters the sums when it is
    complete. The average starts on a window pre-filled with the first rate and the filter at rest at zero,
    which the commuted order does not see; the difference, the first rate times a fixed decaying waveform
    per average length, is added back over the samples where it is above 1e-17 of the signal."""

    def __init__(self, path: PathFilter, gyro_keys: list[tuple[int, int]], medians: list[int], n_accel: int):
        self._path = path
        self._medians = len(medians)
        # The gyro variants are kept grouped by average length (one contiguous block of rows each, written in
        # one pass); `order` maps that back to gyro_keys' order.
        self._blocks: list[tuple[int, slice, npt.NDArray[np.intp] | slice]] = []
        order: list[int] = []
        for q in sorted({p for _, p in gyro_keys}):
            rows = [i for i, m in enumerate(medians) if (m, q) in gyro_keys]
            at = len(order)
            order += [gyro_keys.index((medians[i], q)) for i in rows]
            picked = slice(None) if len(rows) == len(medians) else np.array(rows, dtype=np.intp)
            self._blocks.append((q, slice(at, len(order)), picked))
        self._order = np.argsort(np.array(order))  # internal row of each gyro_keys entry
        self._source = np.array([medians.index(gyro_keys[i][0]) for i in order], dtype=np.int64)
        self._length = np.array([gyro_keys[i][1] for i in order], dtype=np.int64)
        self._longest = max(q for q, _, _ in self._blocks)
        self._inverse_len = np.array([1.0 / q for q, rows, _ in self._blocks for _ in range(rows.stop - rows.start)])
        g = len(gyro_keys)
        self.sum_g = np.zeros(g)
        self.sq_g = np.zeros(g)
        self.cross = np.zeros((g, n_accel))
        self.sum_a = np.zeros(n_accel)
        self.sq_a = np.zeros(n_accel)
        self.n = 0
        self._zi_g: F64 | None = None
        self._zi_a: F64 | None = None
        self._hist = np.zeros((self._medians, self._longest - 1))
        self._first = np.zeros(self._medians)
        self._span = path.decay_samples()
        h = path.gyro(np.eye(1, self._span + self._longest))[0][0]  # the gyro path's impulse response
        self._step = np.concatenate([np.zeros(self._longest), np.cumsum(h)])  # H(j) at j + longest; 0 before 0

    def add(self, sig: Signals) -> None:
        """One block's signals on this axis."""
        a_out, self._zi_a, total, square = self._path.accel_sums(sig.accel_angle, self._zi_a)
        self.sum_a += total
        self.sq_a += square
        if self.n == 0:
            self._first = sig.gyro_median_rate[:, 0].copy()
        z, self._zi_g = self._path.gyro(sig.gyro_median_rate, self._zi_g)
        b = z.shape[1]
        k = self._longest - 1
        ext = np.concatenate([self._hist, z], axis=1) if k else z
        # every gyro variant's output times its length (scaled at the end), and its sums unless corrected below
        corrected = self.n < self._span
        out, total, square = window_sums(ext, k, self._source, self._length, sums=not corrected)
        if corrected:
            for q, rows, picked in self._blocks:
                out[rows] += np.outer(self._first[picked], self._lost(q, b))
            total, square = out.sum(axis=1), np.einsum("ij,ij->i", out, out)
        if k:
            self._hist = ext[:, ext.shape[1] - k :]
        self.sum_g += total
        self.sq_g += square
        self.cross += out @ a_out.T
        self.n += b

    def _lost(self, q: int, b: int) -> F64:
        """What the pre-filled window adds, per unit first rate, to the sum of q outputs at this block's
        samples: the sum over lags 1 .. q-1 of H(n) - H(n - lag); 0 past the span."""
        n = np.arange(self.n, self.n + b)
        at = np.minimum(n, self._span - 1) + self._longest
        out = np.zeros(b)
        for lag in range(1, q):
            out += self._step[at] - self._step[at - lag]
        out[n >= self._span] = 0.0
        return out

    def sigma(self) -> F64:
        """std of gyro path i + accelerometer path j over the record, (G, A) in gyro_keys' order, deg."""
        n = max(self.n, 1)
        inv = self._inverse_len[:, None]
        mean = (self.sum_g[:, None] * inv + self.sum_a[None, :]) / n
        second = (self.sq_g[:, None] * inv**2 + self.sq_a[None, :] + 2 * self.cross * inv) / n
        sigma = np.sqrt(np.maximum(second - mean**2, 0.0))
        return np.asarray(sigma[self._order], dtype=np.float64)


@dataclass(frozen=True)
class StationarySigmas:
    """Per axis name and setting (in the order given): the sigma of every (gyro, accelerometer) pair, (G, A)
    deg; and how many samples they are over."""

    sigma: dict[str, list[F64]]
    samples: int


def stationary_sigmas(
    record: Iterable[tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]],
    paths: Sequence[PathFilter],
    gyro_keys: Sequence[tuple[int, int]],
    accel_keys: Sequence[tuple[int, int]],
    sc: Scales,
    *,
    axes: Sequence[str] = AXES,
    on_block: Callable[[int], None] | None = None,
    temperatures: Iterable[npt.NDArray[np.int64]] | None = None,
) -> StationarySigmas:
    """The stationary sigma of the chain's output on each of `axes` for every setting's paths and every pair
    of variants, over a record given as (gyro, accelerometer) count blocks (B, 3). on_block(samples so far)
    runs after each block (progress, cancellation). temperatures: the die temperature's counts in the same
    blocks (B,), needed when sc turns thermal compensation on."""
    medians = sorted({m for m, _ in gyro_keys})
    pre = {axis: Prefilters(axis, medians, accel_keys, sc) for axis in axes}
    keys = list(itertools.product(range(len(paths)), axes))
    settings = {key: _Setting(paths[key[0]], list(gyro_keys), medians, len(accel_keys)) for key in keys}
    total = 0
    temps: Iterable[npt.NDArray[np.int64] | None] = itertools.repeat(None) if temperatures is None else temperatures
    for (gyro_raw, accel_raw), temp_raw in zip(record, temps, strict=temperatures is not None):
        if gyro_raw.shape[0] == 0:
            continue
        signals = {axis: pre[axis](gyro_raw, accel_raw, temp_raw) for axis in axes}
        for key, setting in settings.items():
            setting.add(signals[key[1]])
        total += gyro_raw.shape[0]
        if on_block is not None:
            on_block(total)
    return StationarySigmas({axis: [settings[(s, axis)].sigma() for s in range(len(paths))] for axis in axes}, total)
