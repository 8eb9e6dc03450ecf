"""The tuner's search as it was before the streamed search (commit 9166412), kept to benchmark against.

hilstation/tune/search.py of that commit, unchanged but for importing that commit's moving median (a partition
per window). Not used by hilstation.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from scipy.signal import lfilter

from benchmarks.baseline.moving_v0 import CausalAverage, CausalMedian
from hilstation.filters import accel_pitch_roll_deg
from hilstation.tune.grid import Grid

F64 = npt.NDArray[np.float64]
SETTLE_BAND = 0.02


@dataclass(frozen=True)
class TuneInputs:
    """A stationary record in raw counts, the scales, and the calibration to apply."""

    gyro_raw: npt.NDArray[np.int64]  # (N, 3)
    accel_raw: npt.NDArray[np.int64]  # (N, 3)
    ts_s: float
    gyro_lsb_per_dps: float
    accel_lsb_per_g: float
    gyro_bias_dps: tuple[float, float, float]
    accel_offset_g: tuple[float, float, float]


def manoeuvre(n: int, ts_s: float) -> tuple[F64, F64]:
    """True pitch and roll (deg) for n samples: 10 deg tilt steps with 0.2 s rises, then 5 deg/s ramps."""
    t = np.asarray(np.arange(n) * ts_s, dtype=np.float64)
    half = t[-1] / 2 if n else 0.0

    def steps(tt: F64) -> F64:
        return _steps(tt, dwell_s=4.0)

    def ramps(tt: F64) -> F64:
        return _ramps(np.asarray(np.mod(tt, RAMP_PERIOD_S), dtype=np.float64))

    shifted = np.asarray(t - half, dtype=np.float64)
    pitch = np.where(t < half, steps(t), ramps(shifted))
    roll = np.where(t < half, ramps(t), steps(shifted))
    return pitch, roll


@dataclass(frozen=True, slots=True)
class Segment:
    """One manoeuvre inside the set: which angle moves ("pitch" or "roll") over samples [start, stop)."""

    name: str
    axis: str
    start: int
    stop: int


@dataclass(frozen=True)
class ManoeuvreSet:
    """The tracking objective's motions, pitch then roll, at rest between them; truth in deg per sample."""

    pitch_deg: F64
    roll_deg: F64
    segments: tuple[Segment, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(seg.name for seg in self.segments))


def _steps(t: F64, dwell_s: float = 3.0) -> F64:
    """10 deg tilt steps with 0.2 s raised-cosine rises, dwell_s apart: 0, +10, 0, -10."""
    levels = np.array([0.0, 10.0, 0.0, -10.0])
    k = np.floor(t / dwell_s).astype(int)
    frac = np.clip((t - dwell_s * k) / 0.2, 0, 1)
    rise = 0.5 - 0.5 * np.cos(np.pi * frac)
    prev, cur = levels[(k - 1) % 4], levels[k % 4]
    return np.asarray(np.where(k == 0, 0.0, prev + (cur - prev) * rise), dtype=np.float64)


RAMP_PERIOD_S = 10.0  # up and down at 5 deg/s between +-10 deg, 1 s holds at each end


def _ramps(t: F64) -> F64:
    """5 deg/s ramps between +-10 deg with 1 s holds (one RAMP_PERIOD_S period, t in [0, RAMP_PERIOD_S])."""
    return np.asarray(np.interp(t, [0, 2, 3, 7, 8, 10], [0, 10, 10, -10, -10, 0]), dtype=np.float64)


def _sine(f_hz: float, amplitude_deg: float) -> Callable[[F64], F64]:
    def shape(t: F64) -> F64:
        return np.asarray(amplitude_deg * np.sin(2 * np.pi * f_hz * t), dtype=np.float64)

    return shape


# (name, duration s, shape): steps and ramps, and sines below, at and above the crossover (0.24 Hz at b 0.985).
# The sines' amplitudes keep the rate under 60 deg/s; each lasts whole periods, so each ends where it began.
MANOEUVRES: tuple[tuple[str, float, Callable[[F64], F64]], ...] = (
    ("steps", 12.0, _steps),
    ("ramps", 10.0, _ramps),
    ("sine 0.05 Hz", 20.0, _sine(0.05, 10.0)),
    ("sine 0.25 Hz", 8.0, _sine(0.25, 10.0)),
    ("sine 1 Hz", 4.0, _sine(1.0, 5.0)),
    ("sine 3 Hz", 2.0, _sine(3.0, 2.0)),
)
REST_S = 1.5  # still between two manoeuvres, and before the first


def manoeuvre_set(ts_s: float) -> ManoeuvreSet:
    """Every manoeuvre on pitch (roll still), then every one on roll (pitch still), REST_S apart."""
    rest = round(REST_S / ts_s)
    pitch: list[F64] = []
    roll: list[F64] = []
    segments: list[Segment] = []
    at = 0
    for axis in ("pitch", "roll"):
        for name, duration_s, shape in MANOEUVRES:
            n = round(duration_s / ts_s)
            moving = shape(np.asarray(np.arange(n) * ts_s, dtype=np.float64))
            still = np.zeros(rest + n)
            motion = np.concatenate([np.zeros(rest), moving])
            pitch.append(motion if axis == "pitch" else still)
            roll.append(motion if axis == "roll" else still)
            segments.append(Segment(name, axis, at + rest, at + rest + n))
            at += rest + n
    return ManoeuvreSet(np.concatenate(pitch), np.concatenate(roll), tuple(segments))


def ideal_counts(
    pitch_deg: F64, roll_deg: F64, ts_s: float, gyro_lsb_per_dps: float, accel_lsb_per_g: float
) -> tuple[F64, F64]:
    """Gyro and accelerometer counts (float) of an ideal board following these angles (no noise, no bias)."""
    th, ph = np.radians(pitch_deg), np.radians(roll_deg)
    accel = np.column_stack([-np.sin(th), np.cos(th) * np.sin(ph), np.cos(th) * np.cos(ph)]) * accel_lsb_per_g
    rate = np.zeros((pitch_deg.size, 3))
    rate[1:, 1] = np.diff(pitch_deg) / ts_s  # the mean rate over each interval: integrates to the angle exactly
    rate[1:, 0] = np.diff(roll_deg) / ts_s
    return rate * gyro_lsb_per_dps, accel


def delay_s(median_len: int, avg_len: int, ts_s: float) -> float:
    return ((median_len - 1) / 2 + (avg_len - 1) / 2) * ts_s


@dataclass(frozen=True)
class Variants:
    """Pre-filtered signals per gyro and per accelerometer variant (the part that does not depend on b)."""

    gyro_keys: list[tuple[int, int]]  # (median, average)
    accel_keys: list[tuple[int, int]]
    rate_pitch: F64  # (G, N) gyro Y rate, deg/s
    rate_roll: F64  # (G, N) gyro X
    acc_pitch: F64  # (A, N) accelerometer pitch, deg
    acc_roll: F64
    m_rate_pitch: F64  # the same on the manoeuvre (G, M)
    m_rate_roll: F64
    m_acc_pitch: F64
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
    inp: TuneInputs, pitch_deg: F64, roll_deg: F64, start: int
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Counts of the board following these angles with the record's own noise from sample `start` on (around
    its mean, repeated when the record is shorter) and its biases and offsets as recorded."""
    n = pitch_deg.size
    ideal_g, ideal_a = ideal_counts(pitch_deg, roll_deg, inp.ts_s, inp.gyro_lsb_per_dps, inp.accel_lsb_per_g)
    rows = np.arange(start, start + n) % inp.gyro_raw.shape[0]
    gyro_mean, accel_mean = np.round(inp.gyro_raw.mean(axis=0)), np.round(inp.accel_raw.mean(axis=0))
    noise_g = inp.gyro_raw[rows] - np.round(inp.gyro_raw[rows].mean(axis=0))
    noise_a = inp.accel_raw[rows] - np.round(inp.accel_raw[rows].mean(axis=0))
    level = accel_mean - np.array([0, 0, inp.accel_lsb_per_g])  # offsets as recorded
    gyro = np.round(ideal_g + noise_g + gyro_mean).astype(np.int64)
    accel = np.round(ideal_a + noise_a + level).astype(np.int64)
    return gyro, accel


def prepare(inp: TuneInputs, grid: Grid, *, manoeuvre_s: float = 60.0) -> Variants:
    """Pre-filter every gyro and accelerometer variant: on the record, on the stationary objective's
    manoeuvre and on the tracking objective's manoeuvre set (one per noise realisation)."""
    n_m = min(inp.gyro_raw.shape[0], int(manoeuvre_s / inp.ts_s))
    truth_p, truth_r = manoeuvre(n_m, inp.ts_s)
    m_gyro, m_accel = _moving_counts(inp, truth_p, truth_r, 0)
    mset = manoeuvre_set(inp.ts_s)
    realisations = int(np.clip(inp.gyro_raw.shape[0] // mset.pitch_deg.size, 1, NOISE_REALISATIONS))
    t_counts = [
        _moving_counts(inp, mset.pitch_deg, mset.roll_deg, k * mset.pitch_deg.size) for k in range(realisations)
    ]
    bias = np.asarray(inp.gyro_bias_dps)
    offset = np.asarray(inp.accel_offset_g)
    gyro_keys = list(itertools.product(grid.gyro_median_len, grid.gyro_avg_len))
    accel_keys = list(itertools.product(grid.accel_median_len, grid.accel_avg_len))
    rp: list[F64] = []
    rr: list[F64] = []
    mrp: list[F64] = []
    mrr: list[F64] = []
    tgp: list[list[F64]] = [[] for _ in t_counts]
    tgr: list[list[F64]] = [[] for _ in t_counts]
    tap: list[list[F64]] = [[] for _ in t_counts]
    tar: list[list[F64]] = [[] for _ in t_counts]
    gyro_pre = [(_Prefilter(inp.gyro_raw[:, :2]), rp, rr), (_Prefilter(m_gyro[:, :2]), mrp, mrr)]
    gyro_pre += [(_Prefilter(g[:, :2]), tgp[k], tgr[k]) for k, (g, _) in enumerate(t_counts)]
    for med, avg in gyro_keys:
        for pre, out_p, out_r in gyro_pre:
            rate = (pre(med, avg) / inp.gyro_lsb_per_dps).astype(np.float32) - bias[:2].astype(np.float32)
            out_p.append(rate[:, 1].astype(np.float64))
            out_r.append(rate[:, 0].astype(np.float64))
    ap: list[F64] = []
    ar: list[F64] = []
    map_: list[F64] = []
    mar: list[F64] = []
    accel_pre = [(_Prefilter(inp.accel_raw), ap, ar), (_Prefilter(m_accel), map_, mar)]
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
        np.array(rp),
        np.array(rr),
        np.array(ap),
        np.array(ar),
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


def _paths(b: float, ts_s: float, rates: F64, angles: F64) -> tuple[F64, F64]:
    gyro_path = lfilter([b * ts_s], [1.0, -b], rates, axis=1)
    zi = b * angles[:, :1]  # the filter starts at the first accelerometer angle
    accel_path, _ = lfilter([1.0 - b], [1.0, -b], angles, axis=1, zi=zi)
    return gyro_path, accel_path


def _sigma(gyro_path: F64, accel_path: F64) -> F64:
    """std of gyro_path[i] + accel_path[j] for every pair, shape (G, A), from one matrix product."""
    gu = gyro_path - gyro_path.mean(axis=1, keepdims=True)
    av = accel_path - accel_path.mean(axis=1, keepdims=True)
    n = gyro_path.shape[1]
    var = (np.einsum("ij,ij->i", gu, gu)[:, None] + np.einsum("ij,ij->i", av, av)[None, :] + 2 * gu @ av.T) / n
    return np.asarray(np.sqrt(np.maximum(var, 0.0)), dtype=np.float64)


def _rms_error(gyro_path: F64, accel_path: F64, truth: F64, skip: int) -> F64:
    """RMS of gyro_path[i] + accel_path[j] - truth, per pair (G, A), after the first `skip` samples."""
    g = gyro_path[:, skip:]
    e = accel_path[:, skip:] - truth[None, skip:]
    n = g.shape[1]
    mse = (np.einsum("ij,ij->i", g, g)[:, None] + np.einsum("ij,ij->i", e, e)[None, :] + 2 * g @ e.T) / n
    return np.asarray(np.sqrt(np.maximum(mse, 0.0)), dtype=np.float64)


def settling_s(b: float, accel_median_len: int, accel_avg_len: int, ts_s: float) -> float:
    """Time until the output stays within 2 % after a unit step of the accelerometer angle (gyro still)."""
    n = int(max(50.0, 20 * b / (1 - b))) + accel_median_len + accel_avg_len
    step = np.ones(n)
    step[0] = 0.0
    pre = CausalAverage(accel_avg_len).process(CausalMedian(accel_median_len).process((step * 1_000_000).astype(int)))
    y = lfilter([1.0 - b], [1.0, -b], np.asarray(pre, dtype=np.float64) / 1_000_000)
    outside = np.flatnonzero(np.abs(1.0 - y) > SETTLE_BAND)
    return float((outside[-1] + 1) * ts_s) if outside.size else 0.0


@dataclass(frozen=True)
class BResult:
    b: float
    sigma_pitch: F64  # (G, A) deg
    sigma_roll: F64
    track_rms: F64  # (G, A) deg, pitch and roll together
    settling_s: F64  # (A,)
    tracking_k: F64 = field(default_factory=lambda: np.zeros((0, 0, 0)))  # (K, G, A) deg, per noise realisation
    tracking_by_manoeuvre: F64 = field(default_factory=lambda: np.zeros((0, 0, 0)))  # (names, G, A) deg


def _set_errors(variants: Variants, b: float) -> tuple[F64, F64]:
    """The tracking error on the manoeuvre set: RMS over its manoeuvres (each weighs the same) per noise
    realisation, (K, G, A), and per manoeuvre over realisations and axes, (names, G, A); deg."""
    mset = variants.mset
    assert mset is not None
    names = mset.names
    per_k = []
    per_name = np.zeros((len(names), variants.t_rate_pitch.shape[1], variants.t_acc_pitch.shape[1]))
    for k in range(variants.t_rate_pitch.shape[0]):
        out = {
            "pitch": _paths(b, variants.ts_s, variants.t_rate_pitch[k], variants.t_acc_pitch[k]),
            "roll": _paths(b, variants.ts_s, variants.t_rate_roll[k], variants.t_acc_roll[k]),
        }
        truth = {"pitch": mset.pitch_deg, "roll": mset.roll_deg}
        mse = np.zeros_like(per_name[0])
        for seg in mset.segments:
            g, a = out[seg.axis]
            part = _rms_error(
                g[:, seg.start : seg.stop], a[:, seg.start : seg.stop], truth[seg.axis][seg.start : seg.stop], 0
            )
            mse += part**2
            per_name[names.index(seg.name)] += part**2
        per_k.append(np.sqrt(mse / len(mset.segments)))
    k = max(1, len(per_k))
    return np.asarray(per_k), np.sqrt(per_name / (2 * k))


def evaluate_b(variants: Variants, b: float, accel_keys: list[tuple[int, int]]) -> BResult:
    """Every (gyro variant, accelerometer variant) pair at one b."""
    ts = variants.ts_s
    gp, ap = _paths(b, ts, variants.rate_pitch, variants.acc_pitch)
    gr, ar = _paths(b, ts, variants.rate_roll, variants.acc_roll)
    mgp, map_ = _paths(b, ts, variants.m_rate_pitch, variants.m_acc_pitch)
    mgr, mar = _paths(b, ts, variants.m_rate_roll, variants.m_acc_roll)
    skip = min(int(2.0 / ts), variants.truth_pitch.size // 4)
    track = np.sqrt(
        (_rms_error(mgp, map_, variants.truth_pitch, skip) ** 2 + _rms_error(mgr, mar, variants.truth_roll, skip) ** 2)
        / 2
    )
    settle = np.array([settling_s(b, m, a, ts) for m, a in accel_keys])
    if variants.mset is None:
        return BResult(b, _sigma(gp, ap), _sigma(gr, ar), track, settle)
    tracking_k, by_name = _set_errors(variants, b)
    return BResult(b, _sigma(gp, ap), _sigma(gr, ar), track, settle, tracking_k, by_name)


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
    tracking_by_manoeuvre_deg: tuple[tuple[str, float], ...] = ()

    @property
    def windows(self) -> tuple[int, int, int, int]:
        return (self.gyro_median_len, self.gyro_avg_len, self.accel_median_len, self.accel_avg_len)

    @property
    def delay_s(self) -> float:
        return max(self.gyro_delay_s, self.accel_delay_s)

    def params(self) -> dict[str, float | int]:
        return {
            "cf_b": self.b,
            "gyro_median_len": self.gyro_median_len,
            "gyro_avg_len": self.gyro_avg_len,
            "accel_median_len": self.accel_median_len,
            "accel_avg_len": self.accel_avg_len,
        }


def candidates(results: list[BResult], variants: Variants) -> list[Candidate]:
    out = []
    ts = variants.ts_s
    names = variants.mset.names if variants.mset is not None else ()
    for r in results:
        for gi, (gm, ga) in enumerate(variants.gyro_keys):
            for ai, (am, aa) in enumerate(variants.accel_keys):
                out.append(
                    Candidate(
                        r.b,
                        gm,
                        ga,
                        am,
                        aa,
                        float(r.sigma_pitch[gi, ai]),
                        float(r.sigma_roll[gi, ai]),
                        float(r.track_rms[gi, ai]),
                        float(r.settling_s[ai]),
                        delay_s(gm, ga, ts),
                        delay_s(am, aa, ts),
                        *_tracking(r, names, gi, ai),
                    )
                )
    return out


def _tracking(
    r: BResult, names: tuple[str, ...], gi: int, ai: int
) -> tuple[float, tuple[float, ...], tuple[tuple[str, float], ...]]:
    if r.tracking_k.size == 0:
        return 0.0, (), ()
    by_noise = r.tracking_k[:, gi, ai]
    return (
        float(np.sqrt(np.mean(by_noise**2))),
        tuple(float(v) for v in by_noise),
        tuple((name, float(r.tracking_by_manoeuvre[i, gi, ai])) for i, name in enumerate(names)),
    )


def pareto(cands: list[Candidate]) -> list[Candidate]:
    """The non-dominated candidates in (stationary pitch sigma, settling time, delay): lower is better in each."""
    pts = np.array([[c.sigma_pitch_deg, c.settling_s, c.delay_s] for c in cands])
    keep = []
    for i, p in enumerate(pts):
        dominated = np.any(np.all(pts <= p, axis=1) & np.any(pts < p, axis=1))
        if not dominated:
            keep.append(cands[i])
    return sorted(keep, key=lambda c: c.sigma_pitch_deg)


@dataclass(frozen=True)
class Choice:
    winner: Candidate
    paper: Candidate
    max_settling_s: float
    max_delay_s: float
    eligible: int
    why: str
    objective: str = "stationary"
    budgets: tuple[tuple[str, float | None], ...] = ()  # name (units in it) -> budget, None = not budgeted
    ties: int = 1  # candidates within the statistical uncertainty of the best tracking error


TIE_SIGMAS = 2.0  # a tracking error within this many standard errors of the best one's is a tie


def tied_with(best: Candidate, other: Candidate) -> bool:
    """other's tracking error is within TIE_SIGMAS standard errors of best's: paired over the noise
    realisations (both saw the same noise), so the noise they share does not count against the difference."""
    d = np.asarray(other.tracking_by_noise_deg) - np.asarray(best.tracking_by_noise_deg)
    if d.size < 2:
        return bool(np.all(np.abs(d) <= 1e-12))
    return float(d.mean()) <= TIE_SIGMAS * float(d.std(ddof=1)) / math.sqrt(d.size) + 1e-15


def choose_tracking(
    cands: list[Candidate],
    paper: Candidate,
    *,
    max_sigma_deg: float | None = None,
    max_gyro_delay_s: float | None = None,
    max_accel_delay_s: float | None = None,
    max_settling_s: float | None = None,
) -> Choice:
    """The lowest tracking error on the manoeuvre set among the combinations whose stationary pitch and roll
    sigma are within max_sigma_deg (default: the paper configuration's, each axis) and whose gyro and
    accelerometer delays are within their budgets (default: the paper's, per path); settling only when
    budgeted. Tracking errors within their statistical uncertainty of the best are ties, broken by the
    lower gyro delay, then the shorter windows."""
    sigma_p = paper.sigma_pitch_deg if max_sigma_deg is None else max_sigma_deg
    sigma_r = paper.sigma_roll_deg if max_sigma_deg is None else max_sigma_deg
    gyro_budget = paper.gyro_delay_s if max_gyro_delay_s is None else max_gyro_delay_s
    accel_budget = paper.accel_delay_s if max_accel_delay_s is None else max_accel_delay_s
    eps = 1e-12
    eligible = [
        c
        for c in cands
        if c.sigma_pitch_deg <= sigma_p + eps
        and c.sigma_roll_deg <= sigma_r + eps
        and c.gyro_delay_s <= gyro_budget + eps
        and c.accel_delay_s <= accel_budget + eps
        and (max_settling_s is None or c.settling_s <= max_settling_s + eps)
    ]
    if not eligible:
        raise ValueError("no combination meets the budgets")
    best = min(eligible, key=lambda c: c.tracking_deg)
    ties = [c for c in eligible if tied_with(best, c)]
    winner = min(ties, key=lambda c: (round(c.gyro_delay_s, 9), sum(c.windows), c.tracking_deg))
    why = (
        f"lowest tracking error of {len(eligible)} combinations within stationary sigma <= {sigma_p:.4f} deg "
        f"(pitch) / {sigma_r:.4f} deg (roll) and delay <= {1000 * gyro_budget:.0f} ms (gyro) / "
        f"{1000 * accel_budget:.0f} ms (accelerometer)"
    )
    if max_settling_s is not None:
        why += f" and settling <= {max_settling_s:.2f} s"
    if len(ties) > 1:
        why += (
            f"; {len(ties)} are within {TIE_SIGMAS:g} standard errors of the best ({best.tracking_deg:.4f} deg): "
            "the lowest gyro delay, then the shortest windows, of those"
        )
    budgets: tuple[tuple[str, float | None], ...] = (
        ("max_sigma_pitch_deg", sigma_p),
        ("max_sigma_roll_deg", sigma_r),
        ("max_gyro_delay_s", gyro_budget),
        ("max_accel_delay_s", accel_budget),
        ("max_settling_s", max_settling_s),
    )
    return Choice(
        winner,
        paper,
        math.inf if max_settling_s is None else max_settling_s,
        max(gyro_budget, accel_budget),
        len(eligible),
        why,
        "tracking",
        budgets,
        len(ties),
    )


def choose(
    cands: list[Candidate], paper: Candidate, *, max_settling_s: float | None = None, max_delay_s: float | None = None
) -> Choice:
    """The lowest stationary pitch sigma within the budgets (default: no worse than the paper's config)."""
    settle_budget = paper.settling_s if max_settling_s is None else max_settling_s
    delay_budget = paper.delay_s if max_delay_s is None else max_delay_s
    eligible = [c for c in cands if c.settling_s <= settle_budget + 1e-12 and c.delay_s <= delay_budget + 1e-12]
    if not eligible:
        raise ValueError("no combination meets the budgets")
    winner = min(eligible, key=lambda c: (c.sigma_pitch_deg, c.track_rms_deg))
    runner = sorted(eligible, key=lambda c: c.sigma_pitch_deg)[1:2]
    binding = []
    lower = [c for c in cands if c.sigma_pitch_deg < winner.sigma_pitch_deg]
    if any(c.settling_s > settle_budget for c in lower):
        binding.append(f"settling time {settle_budget:.2f} s")
    if any(c.delay_s > delay_budget for c in lower):
        binding.append(f"delay {1000 * delay_budget:.0f} ms")
    why = (
        f"lowest stationary pitch sigma of {len(eligible)} combinations within settling <= {settle_budget:.2f} s "
        f"and delay <= {1000 * delay_budget:.0f} ms"
    )
    if binding:
        why += f"; lower sigmas exist only beyond the {' and '.join(binding)} budget"
    if runner:
        r = runner[0]
        why += (
            f"; runner-up b {r.b:g}, windows {r.gyro_median_len}/{r.gyro_avg_len}/{r.accel_median_len}/"
            f"{r.accel_avg_len}: {r.sigma_pitch_deg:.4f} deg"
        )
    budgets: tuple[tuple[str, float | None], ...] = (("max_settling_s", settle_budget), ("max_delay_s", delay_budget))
    return Choice(winner, paper, settle_budget, delay_budget, len(eligible), why, "stationary", budgets)


def find(cands: list[Candidate], b: float, gm: int, ga: int, am: int, aa: int) -> Candidate:  # noqa: PLR0917
    for c in cands:
        if math.isclose(c.b, b) and (c.gyro_median_len, c.gyro_avg_len, c.accel_median_len, c.accel_avg_len) == (
            gm,
            ga,
            am,
            aa,
        ):
            return c
    raise KeyError("combination not in the grid")
