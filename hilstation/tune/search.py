"""Evaluating every combination of the grid on a stationary record and a known manoeuvre (pure).

The fusion stage is linear: for one setting its output is L_g[rate] + L_a[accel angle] (tune/fusion.py), the
first depending only on the gyro pre-filters, the second only on the accelerometer pre-filters. So for each
setting the gyro and accelerometer variants are filtered once (G + A passes instead of G x A), and every
sum's variance comes from sums of products. On the stationary record those sums are streamed chunk by chunk
(tune/stationary.py): memory does not grow with the record. The metrics:

The known motions are in tune/manoeuvres.py, the choice among the candidates in tune/choice.py.

- stationary pitch/roll sigma over the whole record (noise and drift together), degrees;
- tracking error: RMS of (filtered - true) angle on tilt steps and ramps built from ideal sensor counts
  plus the record's own noise (truth known, noise real), degrees;
- settling time: after a step of the accelerometer angle alone, when the output stays within 2 %, seconds;
- delay of the pre-filters: (n - 1) / 2 samples per median and per average, per sensor, seconds.
"""

from __future__ import annotations

import functools
import gc
import itertools
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hilstation.filters import CausalAverage, CausalMedian, accel_pitch_roll_deg
from hilstation.filters.params import ITG3200_TEMP_LSB_PER_DEGC, ITG3200_TEMP_OFFSET_DEGC, ThermalParams
from hilstation.tune.counts_source import Counts, CountsSource
from hilstation.tune.fusion import Fusion, PathFilter
from hilstation.tune.grid import Grid
from hilstation.tune.manoeuvres import ManoeuvreSet, ideal_counts, manoeuvre, manoeuvre_set
from hilstation.tune.stationary import AXES, CHUNK_SAMPLES, Scales, StationarySigmas, stationary_sigmas

F64 = npt.NDArray[np.float64]
SETTLE_BAND = 0.02


@dataclass(frozen=True)
class TuneInputs:
    """A stationary record in raw counts, the scales, and the calibration to apply."""

    counts: CountsSource  # (N, 3) gyro and accelerometer counts: in memory (CountsInMemory) or read from a file
    ts_s: float
    gyro_lsb_per_dps: float
    accel_lsb_per_g: float
    gyro_bias_dps: tuple[float, float, float]
    accel_offset_g: tuple[float, float, float]
    # the board's thermal compensation (the bias and offsets above are then those at its t_ref_c) and the
    # die temperature's scale (LSB/degC) and offset (degC at raw 0)
    thermal: ThermalParams = field(default_factory=ThermalParams)
    temp_lsb_per_degc: float = ITG3200_TEMP_LSB_PER_DEGC
    temp_offset_degc: float = ITG3200_TEMP_OFFSET_DEGC

    @property
    def scales(self) -> Scales:
        return Scales(
            self.gyro_lsb_per_dps,
            self.accel_lsb_per_g,
            self.gyro_bias_dps,
            self.accel_offset_g,
            self.ts_s,
            self.thermal,
            self.temp_lsb_per_degc,
            self.temp_offset_degc,
        )

    def thermal_counts(self, n: int) -> tuple[F64, F64]:
        """What the compensation subtracts from the first n samples, in counts (n, 3) gyro and accelerometer:
        zeros without compensation."""
        n = min(n, self.samples)
        if not self.thermal.enable or n == 0:
            return np.zeros((n, 3)), np.zeros((n, 3))
        temp = next(iter(self.counts.temperature_blocks(n)))
        gyro_tc, accel_tc, _ = self.scales.compensation().offsets(temp)
        scale = np.float64
        return gyro_tc.astype(scale) * self.gyro_lsb_per_dps, accel_tc.astype(scale) * self.accel_lsb_per_g

    @functools.cached_property
    def compensated_mean_counts(self) -> tuple[F64, F64]:
        """The record's mean gyro and accelerometer counts (3,) each with the compensation taken out (one pass
        over the temperatures); the plain means without compensation."""
        gyro_mean, accel_mean = self.counts.mean_counts
        if not self.thermal.enable or self.samples == 0:
            return gyro_mean, accel_mean
        comp = self.scales.compensation()
        sum_g, sum_a = np.zeros(3), np.zeros(3)
        for temp in self.counts.temperature_blocks(CHUNK_SAMPLES):
            gyro_tc, accel_tc, _ = comp.offsets(temp)
            sum_g += gyro_tc.sum(axis=0, dtype=np.float64)
            sum_a += accel_tc.sum(axis=0, dtype=np.float64)
        n = self.samples
        return gyro_mean - sum_g / n * self.gyro_lsb_per_dps, accel_mean - sum_a / n * self.accel_lsb_per_g

    @property
    def samples(self) -> int:
        return self.counts.samples


def delay_s(median_len: int, avg_len: int, ts_s: float) -> float:
    return ((median_len - 1) / 2 + (avg_len - 1) / 2) * ts_s


@dataclass(frozen=True)
class Variants:
    """What every setting is evaluated on: the stationary record (streamed by tune/stationary.py, not copied)
    and the pre-filtered manoeuvres (short), per gyro and per accelerometer variant."""

    gyro_keys: list[tuple[int, int]]  # (median, average)
    accel_keys: list[tuple[int, int]]
    inputs: TuneInputs
    m_rate_pitch: F64  # the stationary objective's manoeuvre: gyro Y rate (G, M), deg/s
    m_rate_roll: F64  # gyro X
    m_acc_pitch: F64  # accelerometer pitch (A, M), deg
    m_acc_roll: F64
    truth_pitch: F64  # (M,)
    truth_roll: F64
    ts_s: float
    # the tracking objective's manoeuvre set, once per noise realisation: (K, G, T) and (K, A, T)
    mset: ManoeuvreSet | None = None
    t_rate_pitch: F64 = field(default_factory=lambda: np.zeros((0, 0, 0)))
    t_rate_roll: F64 = field(default_factory=lambda: np.zeros((0, 0, 0)))
    t_acc_pitch: F64 = field(default_factory=lambda: np.zeros((0, 0, 0)))
    t_acc_roll: F64 = field(default_factory=lambda: np.zeros((0, 0, 0)))


class _Prefilter:
    """median -> average of one signal, the median computed once per length (it is the costly stage and
    every average length shares it)."""

    def __init__(self, raw: npt.NDArray[np.int64]) -> None:
        self._raw = raw
        self._medians: dict[int, npt.NDArray[np.int64]] = {}

    def __call__(self, median_len: int, avg_len: int) -> F64:
        if median_len not in self._medians:
            self._medians[median_len] = CausalMedian(median_len).process(self._raw)
        return np.asarray(CausalAverage(avg_len).process(self._medians[median_len]), dtype=np.float64)


NOISE_REALISATIONS = 4  # the tracking error on this many disjoint stretches of the record's noise


def _moving_counts(
    inp: TuneInputs, head: tuple[Counts, Counts], pitch_deg: F64, roll_deg: F64, start: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Counts of the board following these angles with the record's own noise from sample `start` on (around
    its mean, repeated when the record is shorter) and its biases and offsets as recorded."""
    n = pitch_deg.size
    ideal_g, ideal_a = ideal_counts(pitch_deg, roll_deg, inp.ts_s, inp.gyro_lsb_per_dps, inp.accel_lsb_per_g)
    head_g, head_a = head
    rows = np.arange(start, start + n) % inp.samples  # within the head: see noise_samples
    gyro_mean, accel_mean = inp.compensated_mean_counts
    # with thermal compensation the record's noise is what the compensation leaves: a warming board's drift
    # taken out as the board takes it out
    comp_g, comp_a = inp.thermal_counts(head_g.shape[0])
    gyro_rows = head_g[rows] - comp_g[rows]
    accel_rows = head_a[rows] - comp_a[rows]
    noise_g = gyro_rows - np.round(gyro_rows.mean(axis=0))
    noise_a = accel_rows - np.round(accel_rows.mean(axis=0))
    level = accel_mean - np.array([0, 0, inp.accel_lsb_per_g])  # offsets as recorded
    gyro = np.round(ideal_g + noise_g + gyro_mean).astype(np.int64)
    accel = np.round(ideal_a + noise_a + level).astype(np.int64)
    return gyro, accel


def keys_of(grid: Grid) -> tuple[list[tuple[int, int]], list[tuple[int, int]]]:
    """The grid's gyro and accelerometer variants, (median, average) each, in the order every array uses."""
    return (
        list(itertools.product(grid.gyro_median_len, grid.gyro_avg_len)),
        list(itertools.product(grid.accel_median_len, grid.accel_avg_len)),
    )


def prefilter_manoeuvres(inp: TuneInputs, grid: Grid, *, manoeuvre_s: float = 60.0) -> Variants:
    """Pre-filter every gyro and accelerometer variant on the stationary objective's manoeuvre and on the
    tracking objective's manoeuvre set (one per noise realisation); the record itself is streamed later."""
    n_m = min(inp.samples, int(manoeuvre_s / inp.ts_s))
    truth_p, truth_r = manoeuvre(n_m, inp.ts_s)
    mset = manoeuvre_set(inp.ts_s)
    realisations = int(np.clip(inp.samples // mset.pitch_deg.size, 1, NOISE_REALISATIONS))
    # the noise comes from the record's first samples: every row taken below is within them
    head = inp.counts.head(max(n_m, realisations * mset.pitch_deg.size))
    m_gyro, m_accel = _moving_counts(inp, head, truth_p, truth_r, 0)
    t_counts = [
        _moving_counts(inp, head, mset.pitch_deg, mset.roll_deg, k * mset.pitch_deg.size) for k in range(realisations)
    ]
    bias = np.asarray(inp.gyro_bias_dps)
    offset = np.asarray(inp.accel_offset_g)
    gyro_keys, accel_keys = keys_of(grid)
    mrp: list[F64] = []
    mrr: list[F64] = []
    tgp: list[list[F64]] = [[] for _ in t_counts]
    tgr: list[list[F64]] = [[] for _ in t_counts]
    tap: list[list[F64]] = [[] for _ in t_counts]
    tar: list[list[F64]] = [[] for _ in t_counts]
    gyro_pre = [(_Prefilter(m_gyro[:, :2]), mrp, mrr)]
    gyro_pre += [(_Prefilter(g[:, :2]), tgp[k], tgr[k]) for k, (g, _) in enumerate(t_counts)]
    for med, avg in gyro_keys:
        for pre, out_p, out_r in gyro_pre:
            rate = (pre(med, avg) / inp.gyro_lsb_per_dps).astype(np.float32) - bias[:2].astype(np.float32)
            out_p.append(rate[:, 1].astype(np.float64))
            out_r.append(rate[:, 0].astype(np.float64))
    map_: list[F64] = []
    mar: list[F64] = []
    accel_pre = [(_Prefilter(m_accel), map_, mar)]
    accel_pre += [(_Prefilter(a), tap[k], tar[k]) for k, (_, a) in enumerate(t_counts)]
    for med, avg in accel_keys:
        for pre, out_p, out_r in accel_pre:
            acc_g = ((pre(med, avg) / inp.accel_lsb_per_g) - offset).astype(np.float32)
            pitch, roll = accel_pitch_roll_deg(acc_g)
            out_p.append(pitch.astype(np.float64))
            out_r.append(roll.astype(np.float64))
    return Variants(
        gyro_keys,
        accel_keys,
        inp,
        np.array(mrp),
        np.array(mrr),
        np.array(map_),
        np.array(mar),
        truth_p,
        truth_r,
        inp.ts_s,
        mset,
        np.array(tgp),
        np.array(tgr),
        np.array(tap),
        np.array(tar),
    )


def _paths(path: PathFilter, rates: F64, angles: F64) -> tuple[F64, F64]:
    """The gyro path of rates (G, M) and the accelerometer path of angles (A, M), from the firmware's start."""
    return path.gyro(rates)[0], path.accel(angles)[0]


def _rms_error(gyro_path: F64, accel_path: F64, truth: F64, skip: int) -> F64:
    """RMS of gyro_path[i] + accel_path[j] - truth, per pair (G, A), after the first `skip` samples."""
    g = gyro_path[:, skip:]
    e = accel_path[:, skip:] - truth[None, skip:]
    n = g.shape[1]
    mse = (np.einsum("ij,ij->i", g, g)[:, None] + np.einsum("ij,ij->i", e, e)[None, :] + 2 * g @ e.T) / n
    return np.asarray(np.sqrt(np.maximum(mse, 0.0)), dtype=np.float64)


def settling_s(setting: Fusion | float, accel_median_len: int, accel_avg_len: int, ts_s: float) -> float:
    """Time until the output stays within 2 % after a unit step of the accelerometer angle (gyro still)."""
    fusion = setting if isinstance(setting, Fusion) else Fusion(setting)
    return float(settling_times_s(fusion, [(accel_median_len, accel_avg_len)], ts_s)[0])


def settling_times_s(setting: Fusion, accel_keys: Sequence[tuple[int, int]], ts_s: float) -> F64:
    """settling_s for every accelerometer (median, average), (A,) s, from one step response of the path.

    A unit step at sample 1 leaves a median of m one at sample 1 + m // 2 (the lower middle of the window
    turns when more than half of it is new) and an average of q then ramps it over q samples: the path's
    response is the average over q of its step response delayed by m // 2 (the path is linear)."""
    path = setting.paths(ts_s)
    longest = max(m // 2 + q for m, q in accel_keys)
    n = max(50, path.decay_samples(1e-4)) + longest + 1
    step = np.ones(n)
    step[0] = 0.0
    response = path.accel(step[None, :])[0][0]  # at rest on 0 before the step
    run = np.concatenate([np.zeros(longest + 1), np.cumsum(response)])  # run[j + longest + 1] = sum of response[:j + 1]
    at = np.arange(n) + longest + 1
    out = np.empty(len(accel_keys))
    for i, (m, q) in enumerate(accel_keys):
        d = m // 2
        y = (run[at - d] - run[at - d - q]) / q
        outside = np.flatnonzero(np.abs(1.0 - y) > SETTLE_BAND)
        out[i] = (outside[-1] + 1) * ts_s if outside.size else 0.0
    return out


@dataclass(frozen=True)
class Motion:
    """One setting's errors on the known manoeuvres (everything but the stationary sigma)."""

    track_rms: F64  # (G, A) deg, pitch and roll together, the stationary objective's manoeuvre
    settling_s: F64  # (A,)
    tracking_k: F64  # (K, G, A) deg, per noise realisation of the manoeuvre set
    tracking_by_manoeuvre: F64  # (names, G, A) deg


@dataclass(frozen=True)
class BResult:
    """Every (gyro variant, accelerometer variant) pair at one setting of the fusion stage."""

    b: float
    sigma_pitch: F64  # (G, A) deg
    sigma_roll: F64
    track_rms: F64  # (G, A) deg, pitch and roll together
    settling_s: F64  # (A,)
    tracking_k: F64 = field(default_factory=lambda: np.zeros((0, 0, 0)))  # (K, G, A) deg, per noise realisation
    tracking_by_manoeuvre: F64 = field(default_factory=lambda: np.zeros((0, 0, 0)))  # (names, G, A) deg
    ki: float = 0.0  # the gyro-bias integrator's gain, 1/s^2 (0: the paper's filter)


def _set_errors(variants: Variants, mset: ManoeuvreSet, path: PathFilter) -> tuple[F64, F64]:
    """The tracking error on the manoeuvre set (variants.mset): RMS over its manoeuvres (each weighs the same)
    per noise realisation, (K, G, A), and per manoeuvre over realisations and axes, (names, G, A); deg."""
    names = mset.names
    per_k = []
    per_name = np.zeros((len(names), variants.t_rate_pitch.shape[1], variants.t_acc_pitch.shape[1]))
    truth = {"pitch": mset.pitch_deg, "roll": mset.roll_deg}
    # each axis is filtered only up to its last manoeuvre's end (the filters are causal)
    end = {axis: max(seg.stop for seg in mset.segments if seg.axis == axis) for axis in truth}
    for k in range(variants.t_rate_pitch.shape[0]):
        rates = {"pitch": variants.t_rate_pitch[k], "roll": variants.t_rate_roll[k]}
        angles = {"pitch": variants.t_acc_pitch[k], "roll": variants.t_acc_roll[k]}
        mse = np.zeros_like(per_name[0])
        for axis in truth:
            g, a = _paths(path, rates[axis][:, : end[axis]], angles[axis][:, : end[axis]])
            e = a - truth[axis][None, : end[axis]]
            # per segment: each path's sum of squares, and the pairs' products from one matrix product
            for seg in (seg for seg in mset.segments if seg.axis == axis):
                gs, es = g[:, seg.start : seg.stop], e[:, seg.start : seg.stop]
                sq_g = np.einsum("ij,ij->i", gs, gs)
                sq_e = np.einsum("ij,ij->i", es, es)
                part = (sq_g[:, None] + sq_e[None, :] + 2 * gs @ es.T) / (seg.stop - seg.start)
                part = np.maximum(part, 0.0)
                mse += part
                per_name[names.index(seg.name)] += part
        per_k.append(np.sqrt(mse / len(mset.segments)))
    k = max(1, len(per_k))
    return np.asarray(per_k), np.sqrt(per_name / (2 * k))


def motion(variants: Variants, setting: Fusion) -> Motion:
    """One setting's errors on the manoeuvres, for every pair of variants."""
    ts = variants.ts_s
    path = setting.paths(ts)
    mgp, map_ = _paths(path, variants.m_rate_pitch, variants.m_acc_pitch)
    mgr, mar = _paths(path, variants.m_rate_roll, variants.m_acc_roll)
    skip = min(int(2.0 / ts), variants.truth_pitch.size // 4)
    track = np.sqrt(
        (_rms_error(mgp, map_, variants.truth_pitch, skip) ** 2 + _rms_error(mgr, mar, variants.truth_roll, skip) ** 2)
        / 2
    )
    settle = settling_times_s(setting, variants.accel_keys, ts)
    if variants.mset is None:
        return Motion(track, settle, np.zeros((0, 0, 0)), np.zeros((0, 0, 0)))
    tracking_k, by_name = _set_errors(variants, variants.mset, path)
    return Motion(track, settle, tracking_k, by_name)


def stationary_of(  # noqa: PLR0917
    inputs: TuneInputs,
    gyro_keys: Sequence[tuple[int, int]],
    accel_keys: Sequence[tuple[int, int]],
    settings: Sequence[Fusion],
    axes: Sequence[str] = AXES,
    on_block: Callable[[int], None] | None = None,
) -> StationarySigmas:
    """The stationary sigma of every pair of variants at every setting, on the given axes, in one streamed
    pass over the record (tune/stationary.py)."""
    return stationary_sigmas(
        inputs.counts.blocks(CHUNK_SAMPLES),
        [s.paths(inputs.ts_s) for s in settings],
        gyro_keys,
        accel_keys,
        inputs.scales,
        axes=axes,
        on_block=on_block,
        temperatures=inputs.counts.temperature_blocks(CHUNK_SAMPLES) if inputs.thermal.enable else None,
    )


def setting_result(setting: Fusion, sigma_pitch: F64, sigma_roll: F64, m: Motion) -> BResult:
    """One setting's results: its stationary sigmas (G, A) deg, and its errors on the manoeuvres."""
    return BResult(
        setting.b,
        sigma_pitch,
        sigma_roll,
        m.track_rms,
        m.settling_s,
        m.tracking_k,
        m.tracking_by_manoeuvre,
        setting.ki,
    )


def settings_of(grid: Grid) -> list[Fusion]:
    """Every fusion setting of the grid: each ki (0 first, the paper's filter), each b."""
    return [Fusion(b, ki) for ki in grid.ki for b in grid.b]


def evaluate(variants: Variants, settings: Sequence[Fusion]) -> list[BResult]:
    """Every (gyro variant, accelerometer variant) pair at every setting, in this process."""
    st = stationary_of(variants.inputs, variants.gyro_keys, variants.accel_keys, settings)
    return [
        setting_result(s, st.sigma["pitch"][i], st.sigma["roll"][i], motion(variants, s))
        for i, s in enumerate(settings)
    ]


@dataclass(frozen=True)
class Candidate:
    b: float
    gyro_median_len: int
    gyro_avg_len: int
    accel_median_len: int
    accel_avg_len: int
    sigma_pitch_deg: float
    sigma_roll_deg: float
    track_rms_deg: float
    settling_s: float
    gyro_delay_s: float
    accel_delay_s: float
    # the tracking objective: RMS error on the manoeuvre set (deg), per noise realisation, per manoeuvre
    tracking_deg: float = 0.0
    tracking_by_noise_deg: tuple[float, ...] = ()
    tracking_by_manoeuvre_deg: tuple[float, ...] = ()  # in the order of manoeuvre_names
    ki: float = 0.0  # the gyro-bias integrator's gain, 1/s^2: 0 = the paper's filter (fusion 0), else fusion 1
    manoeuvre_names: tuple[str, ...] = ()  # one tuple shared by every candidate of a search

    @property
    def tracking_per_manoeuvre(self) -> tuple[tuple[str, float], ...]:
        """(manoeuvre name, tracking error deg) pairs."""
        return tuple(zip(self.manoeuvre_names, self.tracking_by_manoeuvre_deg, strict=True))

    @property
    def fusion(self) -> int:
        return 0 if self.ki == 0.0 else 1

    @property
    def label(self) -> str:
        """b, ki if any, and the windows: 'b 0.99 1/3/1/9' or 'b 0.99 ki 0.1 1/3/1/9'."""
        ki = f" ki {self.ki:g}" if self.ki else ""
        return f"b {self.b:g}{ki} {'/'.join(map(str, self.windows))}"

    @property
    def windows(self) -> tuple[int, int, int, int]:
        return (self.gyro_median_len, self.gyro_avg_len, self.accel_median_len, self.accel_avg_len)

    @property
    def delay_s(self) -> float:
        return max(self.gyro_delay_s, self.accel_delay_s)

    def params(self) -> dict[str, float | int]:
        return {
            "cf_b": self.b,
            "fusion": self.fusion,
            "cf_ki": self.ki,
            "gyro_median_len": self.gyro_median_len,
            "gyro_avg_len": self.gyro_avg_len,
            "accel_median_len": self.accel_median_len,
            "accel_avg_len": self.accel_avg_len,
        }


def candidates(results: list[BResult], variants: Variants) -> list[Candidate]:
    """Every combination of every setting, in (setting, gyro variant, accelerometer variant) order. Each
    setting's arrays become Python lists once: a candidate is built from plain numbers."""
    with _no_cyclic_gc():  # tens of thousands of small acyclic objects: each collection would rescan them all
        return _candidates(results, variants)


@contextmanager
def _no_cyclic_gc() -> Iterator[None]:
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _candidates(results: list[BResult], variants: Variants) -> list[Candidate]:
    out = []
    ts = variants.ts_s
    names = variants.mset.names if variants.mset is not None else ()
    gyro_delay = [delay_s(m, q, ts) for m, q in variants.gyro_keys]
    accel_delay = [delay_s(m, q, ts) for m, q in variants.accel_keys]
    for r in results:
        sigma_p, sigma_r, track = r.sigma_pitch.tolist(), r.sigma_roll.tolist(), r.track_rms.tolist()
        settle = r.settling_s.tolist()
        tracking: list[list[tuple[float, tuple[float, ...], tuple[float, ...]]]]
        if r.tracking_k.size == 0:
            tracking = [[(0.0, (), ())] * len(variants.accel_keys) for _ in variants.gyro_keys]
        else:
            rms = np.sqrt(np.mean(r.tracking_k**2, axis=0)).tolist()
            by_noise = np.moveaxis(r.tracking_k, 0, -1).tolist()
            by_name = np.moveaxis(r.tracking_by_manoeuvre, 0, -1).tolist()
            tracking = [
                [(rms[gi][ai], tuple(by_noise[gi][ai]), tuple(by_name[gi][ai])) for ai in range(len(rms[gi]))]
                for gi in range(len(rms))
            ]
        for gi, (gm, ga) in enumerate(variants.gyro_keys):
            for ai, (am, aa) in enumerate(variants.accel_keys):
                out.append(
                    Candidate(
                        r.b,
                        gm,
                        ga,
                        am,
                        aa,
                        sigma_p[gi][ai],
                        sigma_r[gi][ai],
                        track[gi][ai],
                        settle[ai],
                        gyro_delay[gi],
                        accel_delay[ai],
                        *tracking[gi][ai],
                        ki=r.ki,
                        manoeuvre_names=names if r.tracking_k.size else (),
                    )
                )
    return out
