"""Overlapping Allan deviation with confidence intervals, and the IEEE 952 noise terms (pure numpy/scipy).

For a rate y sampled every Ts (N samples), with phase theta[0] = 0, theta[k] = Ts * sum(y[:k]) (N + 1
points) and tau = m Ts:

    sigma^2(tau) = sum_k (theta[k + 2m] - 2 theta[k + m] + theta[k])^2 / (2 tau^2 (N + 1 - 2m))

which is what allantools' oadev computes for frequency data (the tests hold them equal to 1e-9).

Noise model (IEEE Std 952, Annex C), each term in the units of the rate y:
    sigma^2(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3 + R^2 tau^2 / 2
Q quantization (slope -1), N angle/velocity random walk (-1/2), B bias instability (0; the flat minimum
is 0.6643 B), K rate random walk (+1/2), R rate ramp (+1).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.polynomial import chebyshev
from scipy.special import chdtrc, chdtri  # chi2.sf(x, df) = chdtrc(df, x); chi2.ppf(q, df) = chdtri(df, 1 - q)

from hilstation.calib.allan_sums import (
    conditioned_phase,
    conditioned_phases,
    every_second_difference_sum,
    second_difference_sums,
    second_difference_sums_rows,
)
from hilstation.calib.nnls_rows import nnls_rows, weighted_nnls_rows

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

TERMS = ("Q", "N", "B", "K", "R")
_SLOPE = {"Q": -1.0, "N": -0.5, "B": 0.0, "K": 0.5, "R": 1.0}


def log_spaced_m(n_samples: int, *, per_decade: int = 10, max_fraction: float = 0.25) -> I64:
    """Cluster sizes m from 1 to max_fraction * n_samples, log-spaced, unique."""
    top = max(1, int(n_samples * max_fraction))
    count = max(2, int(math.log10(top) * per_decade) + 1) if top > 1 else 1
    return np.unique(np.round(np.logspace(0, math.log10(top), count)).astype(np.int64))


def overlapping_avar(rate: npt.ArrayLike, ts_s: float, m: npt.ArrayLike) -> F64:
    """Overlapping Allan variance of rate (shape (N,) or (N, axes)) at tau = m * ts_s; shape (len(m), axes...).

    The sums of squared second differences are compiled (calib/allan_sums.py): one pass over the record per m,
    about 10x numpy's three passes and a dot product."""
    y = np.asarray(rate, dtype=np.float64)
    flat = y.reshape(y.shape[0], -1)
    n_phase = flat.shape[0] + 1
    ms = np.asarray(m, dtype=np.int64)
    bad = ms[(ms < 1) | (2 * ms >= n_phase)]
    if bad.size:
        raise ValueError(f"m = {bad[0]} needs at least {2 * bad[0] + 1} phase points, have {n_phase}")
    tau = ms * ts_s
    scale = 2.0 * tau * tau * (n_phase - 2 * ms)
    if flat.shape[1] == 1:
        out = (second_difference_sums(conditioned_phase(flat[:, 0], ts_s), ms) / scale)[:, None]
    else:
        out = second_difference_sums_rows(conditioned_phases(flat, ts_s), ms) / scale[:, None]
    return np.asarray(out, dtype=np.float64).reshape((ms.size, *y.shape[1:]))


def edf_overlapping(n_phase: int, m: npt.ArrayLike, alpha: npt.ArrayLike) -> F64:
    """Equivalent degrees of freedom of an overlapping Allan variance (NIST SP 1065, Table 5), elementwise over
    arrays of m (averaging factors) and alpha (same shape, or a scalar); at least 1 each.

    alpha is the frequency-noise power-law exponent: +2 white PM, +1 flicker PM, 0 white FM, -1 flicker FM,
    -2 random-walk FM. n_phase is the number of phase points."""
    n = float(n_phase)
    mf = np.asarray(m, dtype=np.float64)
    al = np.broadcast_to(np.asarray(alpha, dtype=np.int64), mf.shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        white_pm = (n + 1) * (n - 2 * mf) / (2 * (n - mf))
        flicker_pm = np.exp(np.sqrt(np.log((n - 1) / (2 * mf)) * np.log((2 * mf + 1) * (n - 1) / 4)))
        white_fm = (3 * (n - 1) / (2 * mf) - 2 * (n - 2) / n) * 4 * mf * mf / (4 * mf * mf + 5)
        flicker_fm = np.where(mf == 1, 2 * (n - 2) / (2.3 * n - 4.9), 5 * n * n / (4 * mf * (n + 3 * mf)))
        rw_fm = (n - 2) / (mf * (n - 3) ** 2) * ((n - 1) ** 2 - 3 * mf * (n - 1) + 4 * mf * mf)
    edf = np.select([al == 2, al == 1, al == 0, al == -1], [white_pm, flicker_pm, white_fm, flicker_fm], rw_fm)
    return np.asarray(np.maximum(edf, 1.0), dtype=np.float64)


@dataclass(frozen=True)
class AllanCurve:
    """One axis's Allan deviation with 95% confidence intervals. Units: those of the rate."""

    tau_s: F64
    adev: F64
    lo: F64  # 95% lower bound
    hi: F64  # 95% upper bound
    edf: F64
    n_samples: int
    ts_s: float
    # the EDF if each point were of the noise type with the fewest (white, flicker or random-walk rate noise):
    # what a point is surely worth, since at the longest taus the local slope that picks the type is noise
    edf_floor: F64


def local_alpha(tau_s: F64, adev: F64, *, half_width: int = 2) -> I64:
    """Power-law noise type at each tau, from the slope of log(adev) vs log(tau) over 2*half_width+1 points.

    A straight-line fit over neighbours, not a two-point difference: at long tau the curve is noisy, and a
    spurious steep slope would call it white phase noise, whose degrees of freedom do not fall with m. The
    fits of every window come from running sums (one pass, whatever the number of taus).
    """
    n = tau_s.size
    if n < 3:
        return np.zeros(n, dtype=np.int64)
    lx, ly = np.log(tau_s), np.log(np.maximum(adev, 1e-300))
    i = np.arange(n)
    lo, hi = np.maximum(0, i - half_width), np.minimum(n, i + half_width + 1)

    def window(v: F64) -> F64:
        c = np.concatenate([[0.0], np.cumsum(v)])
        return np.asarray(c[hi] - c[lo], dtype=np.float64)

    # centred on each window's first point: the sums stay small, so the slope keeps its digits
    count = (hi - lo).astype(np.float64)
    x0 = lx[lo]
    sx = window(lx) - count * x0
    sxx = window(lx * lx) - 2 * x0 * window(lx) + count * x0 * x0
    sy = window(ly)
    sxy = window(lx * ly) - x0 * sy
    slope = (count * sxy - sx * sy) / (count * sxx - sx * sx)
    return np.asarray(np.clip(np.round(-2 * slope - 1), -2, 2), dtype=np.int64)


CHI2_NODES = 40  # Chebyshev nodes of each interval factor: 1e-14 of chdtri's own value from d = 1 to 1e8


@functools.cache
def _factor_series(q: float) -> F64:
    """Chebyshev coefficients of log(d / chdtri(d, q)) in x = 2 / sqrt(d) - 1 (x in (-1, 1] for d >= 1): the
    factor is analytic in 1 / sqrt(d), 1 + O(1 / sqrt(d)) for large d."""
    x = np.cos(np.pi * (np.arange(CHI2_NODES) + 0.5) / CHI2_NODES)
    d = 4.0 / (x + 1.0) ** 2
    return np.asarray(chebyshev.chebfit(x, np.log(d / chdtri(d, q)), CHI2_NODES - 1), dtype=np.float64)


def _factor(d: F64, q: float) -> F64:
    """d / chdtri(d, q) elementwise: for d >= 1 from the series (chdtri costs 0.35 us a value; every tau of an
    hour has 90,000 of them), below that or not finite from chdtri itself."""
    out = np.empty_like(d)
    fit = np.isfinite(d) & (d >= 1.0)
    out[fit] = np.exp(chebyshev.chebval(2.0 / np.sqrt(d[fit]) - 1.0, _factor_series(q)))
    rest = ~fit
    out[rest] = d[rest] / chdtri(d[rest], q)
    return out


def chi2_interval(dof: npt.ArrayLike) -> tuple[F64, F64]:
    """The factors that take a variance estimate on `dof` degrees of freedom (a scaled chi-square) to its 95%
    interval: (dof / chi2_0.975, dof / chi2_0.025), to 1e-13 of scipy's chdtri."""
    d = np.asarray(dof, dtype=np.float64)
    flat = d.reshape(-1)
    lo, hi = _factor(flat, 0.025).reshape(d.shape), _factor(flat, 0.975).reshape(d.shape)
    return np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)


def allan_curves(
    rate: npt.ArrayLike,
    ts_s: float,
    m: npt.ArrayLike | str | None = None,
    *,
    segments: Sequence[tuple[int, int]] | None = None,
) -> list[AllanCurve]:
    """Allan deviation curves, one per column of rate (shape (N,) or (N, axes)). m: the cluster sizes (default
    log-spaced, 10 a decade), or "every" for every m = 1 .. N / 4 (by FFT: an hour's every tau in about 0.07 s with
    its intervals, not the seconds of direct sums).

    segments: (start, stop) sample ranges of rate to use (default: all of it). Each cluster lies inside one
    segment: the variance pools the squared differences of every segment long enough for the tau, and the
    degrees of freedom add up, so a still record with the moving parts cut out is one curve without a
    jump where the parts meet. The taus reach a quarter of the longest segment.
    """
    y = np.asarray(rate, dtype=np.float64)
    flat = y.reshape(y.shape[0], -1)
    spans = [(0, flat.shape[0])] if segments is None else [(int(a), int(b)) for a, b in segments if b - a >= 2]
    if not spans:
        raise ValueError("no segment of at least 2 samples")
    longest = max(b - a for a, b in spans)
    every = isinstance(m, str) and m == "every"
    ms = log_spaced_m(longest) if m is None else every_m(longest) if every else np.asarray(m, dtype=np.int64)
    sums = np.zeros((ms.size, flat.shape[1]))
    counts = np.zeros(ms.size)
    phases = []
    for a, b in spans:
        n_phase = b - a + 1
        ok = 2 * ms < n_phase
        if every and np.any(ok):  # every m: by FFT (calib/allan_sums.py), a segment's valid m are 1 .. top
            top = int(ms[ok][-1])
            scale = 2.0 * (ms[:top] * ts_s) ** 2  # as overlapping_avar divides each m's sum (besides its count)
            for j in range(flat.shape[1]):
                sums[:top, j] += every_second_difference_sum(conditioned_phase(flat[a:b, j], ts_s), top) / scale
            counts[ok] += n_phase - 2 * ms[ok]
        elif np.any(ok):
            # overlapping_avar's mean times its count is the segment's sum of squared second differences over
            # 2 tau^2
            sums[ok] += (
                overlapping_avar(flat[a:b], ts_s, ms[ok]).reshape(int(ok.sum()), -1) * (n_phase - 2 * ms[ok])[:, None]
            )
            counts[ok] += n_phase - 2 * ms[ok]
        phases.append(n_phase)
    avar = sums / counts[:, None]
    tau = np.asarray(ms * ts_s, dtype=np.float64)
    curves = []
    used = sum(b - a for a, b in spans)
    floor = np.zeros(ms.size)
    for n_phase in phases:
        ok = 2 * ms < n_phase
        cap = 1.5 * (n_phase - 1) / ms[ok]
        fewest = np.minimum.reduce([edf_overlapping(n_phase, ms[ok], al) for al in (0, -1, -2)])
        floor[ok] += np.minimum(fewest, cap)
    for j in range(flat.shape[1]):
        adev = np.asarray(np.sqrt(avar[:, j]), dtype=np.float64)
        alpha = local_alpha(tau, adev)
        edf = np.zeros(ms.size)
        for n_phase in phases:
            ok = 2 * ms < n_phase
            # never more than the overlapping clusters support
            edf[ok] += np.minimum(edf_overlapping(n_phase, ms[ok], alpha[ok]), 1.5 * (n_phase - 1) / ms[ok])
        lo_factor, hi_factor = chi2_interval(edf)
        lo, hi = adev * np.sqrt(lo_factor), adev * np.sqrt(hi_factor)
        curves.append(AllanCurve(tau, adev, lo, hi, edf, used, ts_s, np.minimum(floor, edf)))
    return curves


FITTED = ("Q", "N", "B", "K")  # the rate ramp R is left out of the fit (fit_noise)
# rate random walk is reported only when the rise it explains would come about by chance less often than this
# under the other terms: flicker's own wander lifts the few longest clusters of a record as often as not
K_SIGNIFICANCE = 1e-6


@dataclass(frozen=True)
class NoiseTerm:
    """A fitted term where the curve supports it; `value` is None when it does not (the note says why)."""

    name: str
    value: float | None  # in the rate's units: Q [u*s], N [u*sqrt(s)], B [u], K [u/sqrt(s)], R [u/s]
    tau_range_s: tuple[float, float] | None  # where the term dominates the fitted model
    note: str
    ci95: tuple[float, float] | None = None  # 95% interval of the value (_term_interval)


@dataclass(frozen=True)
class NoiseFit:
    terms: dict[str, NoiseTerm]
    coefficients: dict[str, float]  # the fit's value of every term (its square is the variance coefficient)
    min_adev: float
    min_tau_s: float

    def model_adev(self, tau_s: npt.ArrayLike) -> F64:
        """The fitted model (all fitted terms) at tau_s."""
        t = np.asarray(tau_s, dtype=np.float64)
        return np.asarray(np.sqrt(basis_of(t) @ self._coef()), dtype=np.float64)

    def _coef(self) -> F64:
        return np.array([self.coefficients[k] ** 2 for k in TERMS])


FLICKER_AVAR = 2 * math.log(2) / math.pi  # the Allan variance of flicker is FLICKER_AVAR * B^2 at every tau


def basis_of(tau: F64) -> F64:
    """The Allan variance of each term at unit coefficient, shape (len(tau), 5): columns Q, N, B, K, R."""
    return np.column_stack([3 / tau**2, 1 / tau, np.full_like(tau, FLICKER_AVAR), tau / 3, tau**2 / 2])


def weighted_nnls(basis: F64, avar: F64, edf: F64, iterations: int = 5) -> F64:
    """Non-negative least squares of the Allan variances, each weighted by its own uncertainty,
    sd = model * sqrt(2 / edf) (chi-square with edf degrees of freedom). The weights use the model, not the
    data, so that points which came out low do not pull the fit down (a model a quarter of the point's value
    at the least); iterated from the data. The iteration is the bootstrap's (calib/nnls_rows.py) on one row."""
    solve = nnls_rows if basis.shape[0] >= basis.shape[1] else _scipy_nnls_rows
    return np.asarray(weighted_nnls_rows(basis, avar[:, None], edf, iterations, solve)[0], dtype=np.float64)


def _scipy_nnls_rows(a: F64, b: F64) -> F64:
    """scipy's active-set nnls, row by row, for a basis with fewer taus than terms: nnls_rows's exact solver (the
    one taken otherwise, which saves a command scipy.optimize's import, a third of a second of CPU) needs full
    column rank."""
    from scipy.optimize import nnls  # noqa: PLC0415 (a basis short of rank only: see above)

    return np.array([nnls(a[r], b[r])[0] for r in range(a.shape[0])], dtype=np.float64)


def fit_noise(curve: AllanCurve, *, min_decades: float = 0.5) -> NoiseFit:
    """Fit the IEEE 952 terms Q, N, B, K jointly: non-negative least squares of the Allan variance, each
    point weighted by its own chi-square uncertainty (its EDF) around the model, iterated (the maximum
    likelihood fit for independent points).

    A term is reported where it carries more than half the model's variance over at least `min_decades`
    of the measured taus; otherwise its value is None and the note says why. R is not fitted.
    """
    tau, avar = curve.tau_s, curve.adev**2
    basis = basis_of(tau)
    fitted = [TERMS.index(t) for t in FITTED]
    coef = np.zeros(len(TERMS))
    coef[fitted] = weighted_nnls(basis[:, fitted], avar, curve.edf)
    contributions = basis * coef
    shares = contributions / np.maximum(contributions.sum(axis=1), 1e-300)[:, None]
    i_min = int(np.argmin(curve.adev))
    terms: dict[str, NoiseTerm] = {}
    for k, name in enumerate(TERMS):
        share = shares[:, k]
        span = _longest_run(np.log10(tau), share > 0.5)
        if name not in FITTED:
            note = "not fitted: within one record a rate ramp cannot be told from rate random walk"
            terms[name] = NoiseTerm(name, None, None, note)
        elif span is None or span[1] - span[0] < min_decades:
            where = "beyond the longest tau" if _SLOPE[name] > 0 else "below the shortest tau"
            if name == "B":
                where = "between the slopes, never flat for long enough"
            note = f"slope {_SLOPE[name]:+g} region not reached ({where})"
            terms[name] = NoiseTerm(name, None, None, note)
        elif name == "K" and _rise_p_value(curve, basis, share) > K_SIGNIFICANCE:
            terms[name] = NoiseTerm(
                name,
                None,
                (10 ** span[0], 10 ** span[1]),
                "slope +0.5 not told apart: the rise at the longest taus is within what flicker and white noise "
                "give by chance there (few independent clusters); a longer record would tell",
            )
        else:
            terms[name] = NoiseTerm(
                name,
                math.sqrt(coef[k]),
                (10 ** span[0], 10 ** span[1]),
                f"joint weighted fit; dominates {10 ** span[0]:.3g}-{10 ** span[1]:.3g} s",
                _bootstrap_interval(curve, coef, k)
                if name in ("B", "K")
                else _term_interval(float(coef[k]), share, curve.edf),
            )
    return NoiseFit(
        terms,
        {n: math.sqrt(c) if c > 0 else 0.0 for n, c in zip(TERMS, coef, strict=True)},
        float(curve.adev[i_min]),
        float(tau[i_min]),
    )


def _term_interval(c: float, share: F64, edf: F64) -> tuple[float, float]:
    """95% interval of sqrt(c) for a fitted variance coefficient c, as a scaled chi-square on the degrees of
    freedom of the single point that tells most of it (its EDF times the term's share there, squared). One
    point, not the sum over points: overlapping clusters of neighbouring taus share their data, and the
    longest ones, which decide B and K, are nearly the same clusters."""
    lo, hi = chi2_interval(max(float(np.max(edf * share**2)), 1.0))
    return math.sqrt(c * float(lo)), math.sqrt(c * float(hi))


BOOTSTRAP_REPLICAS = 200
BOOTSTRAP_BINS = 4096  # the replicas are made at the rate of bin means: B and K live at the long taus
# record lengths of 1/f spectrum behind each replica: below 1 / (2 T) flicker moves the Allan variance at
# tau <= T / 4 by (pi f tau)^2 of its power, so two are enough for the refit
FLICKER_SPAN = 2


@functools.lru_cache(maxsize=1)
def _unit_replicas(n_bins: int, count: int, flicker: bool) -> tuple[F64, F64, F64]:
    """The bootstrap's draws at unit strength, (count, n_bins) each: white noise of variance 1, flicker of
    spectrum 1 / (pi f) at unit B (its amplitude, m / sqrt(4 pi k) at bin k of m, does not depend on the bin
    width), and the random walk of unit steps. Drawn from one seed in one order (white, flicker if any, walk),
    so every curve of a calibration, whatever its N, B and K, is refitted on the same records: the six gyro
    and accelerometer fits of a calibration share one set of draws (25 ms of the generator each) instead of
    drawing the same numbers again. The one set kept is about 20 MB."""
    rng = np.random.default_rng(0)
    white = rng.normal(size=(count, n_bins))
    pink = np.zeros((count, n_bins))
    if flicker:
        m = n_bins * FLICKER_SPAN
        k = np.arange(m // 2 + 1, dtype=np.float64)
        amplitude = np.zeros_like(k)
        amplitude[1:] = m / np.sqrt(4 * math.pi * k[1:])
        spectrum = np.empty((count, k.size), dtype=np.complex128)
        spectrum.real = rng.normal(size=(count, k.size))
        spectrum.imag = rng.normal(size=(count, k.size))
        spectrum *= amplitude
        long = np.fft.irfft(spectrum, m, axis=1)
        start = rng.integers(0, m - n_bins + 1, count)
        windows = np.lib.stride_tricks.sliding_window_view(long, n_bins, axis=1)  # a view: rows are copied once
        pink = np.ascontiguousarray(windows[np.arange(count), start])
    walk = np.cumsum(rng.normal(size=(count, n_bins)), axis=1)
    for draws in (white, pink, walk):
        draws.flags.writeable = False  # shared by every caller
    return white, pink, walk


def _replicas(n_bins: int, bin_s: float, coef: F64, count: int) -> F64:
    """`count` records of bin means (shape (n_bins, count), rate units) of noise with the fitted N, B, K:
    white of variance N^2 / bin, flicker of one-sided spectrum B^2 / (pi f) from FFT over FLICKER_SPAN record
    lengths (a random window of it), rate random walk of K^2 bin per step."""
    n2, b2, k2 = (float(coef[TERMS.index(t)]) for t in ("N", "B", "K"))
    white, pink, walk = _unit_replicas(n_bins, count, b2 > 0)
    y = white * math.sqrt(n2 / bin_s)
    if b2 > 0:
        y += pink * math.sqrt(b2)
    if k2 > 0:
        y += walk * math.sqrt(k2 * bin_s)
    return np.asarray(y.T, dtype=np.float64)


def _bootstrap_interval(curve: AllanCurve, coef: F64, k: int) -> tuple[float, float]:
    """95% interval of term k (B or K) by parametric bootstrap: BOOTSTRAP_REPLICAS records as long as this
    one, made from the fitted model at the rate of bin means, each refitted as the record was; the interval
    is the 2.5 and 97.5 percentiles of the refitted values (Efron's percentile interval).

    Where the rise of K meets the plateau of B the two trade, and the refits trade as the fit did: one-point
    chi-square intervals held the truth on 26 of 33 reported K of a strong-random-walk population and 30 of
    36 B there, these on 32 of 33 and 35 of 36. Seeded, so a record gives the same interval every time."""
    n_bins = min(curve.n_samples, BOOTSTRAP_BINS)
    width = max(1, curve.n_samples // n_bins)
    bin_s = width * curve.ts_s
    y = _replicas(n_bins, bin_s, coef, BOOTSTRAP_REPLICAS)
    ms = log_spaced_m(n_bins)
    avar = overlapping_avar(y, bin_s, ms)  # (taus, replicas)
    edf = allan_curves(y[:, 0], bin_s, ms)[0].edf  # the noise types are the model's: one replica tells them
    fitted = [TERMS.index(t) for t in FITTED]
    basis = basis_of(np.asarray(ms * bin_s, dtype=np.float64))[:, fitted]
    j = fitted.index(k)
    values = np.sqrt(weighted_nnls_rows(basis, avar, edf)[:, j])  # every replica's refit at once
    lo, hi = np.quantile(values, [0.025, 0.975])
    return float(lo), float(hi)


def _rise_p_value(curve: AllanCurve, basis: F64, share_k: F64) -> float:
    """How likely the curve's rise where K dominates is without K: the fit of Q, N and B alone, and at each
    point where K carries half the model the chance of a point that high on its own EDF (chi-square); the
    smallest of those, taken as one test because the points share their clusters."""
    idx = [TERMS.index(t) for t in ("Q", "N", "B")]
    avar = curve.adev**2
    without = basis[:, idx] @ weighted_nnls(basis[:, idx], avar, curve.edf)
    # every point at once (an every-tau curve has tens of thousands where K carries half the model)
    at = np.flatnonzero((share_k > 0.5) & (without > 0))
    if at.size == 0:
        return 1.0
    return float(np.min(chdtrc(curve.edf[at], curve.edf[at] * avar[at] / without[at])))


def _longest_run(x: F64, mask: npt.NDArray[np.bool_]) -> tuple[float, float] | None:
    """(x at its first point, x at its last) of the run of True in mask that spans the most x (the first of
    equal ones), or None if mask has no True."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)  # stops one past each run
    if starts.size == 0:
        return None
    k = int(np.argmax(x[stops - 1] - x[starts]))
    return float(x[starts[k]]), float(x[stops[k] - 1])


# where IEEE 952 reads each term off its asymptote (Annex C): Q at tau = sqrt(3) s, N at 1 s, K at 3 s, R at
# sqrt(2) s, where the asymptote's value is the term itself; B on the flat part, at 0.6643 B
READ_OFF_TAU_S = {"Q": math.sqrt(3.0), "N": 1.0, "K": 3.0, "R": math.sqrt(2.0)}
FLAT_FACTOR = math.sqrt(FLICKER_AVAR)  # 0.6643: the flat part of the curve is this times B
SLOPES = dict(_SLOPE)  # each term's slope on a log-log Allan plot


def term_adev(name: str, value: float, tau_s: npt.ArrayLike) -> F64:
    """The Allan deviation of term `name` (Q N B K R) alone, of the given value, at tau_s: its asymptote."""
    t = np.asarray(tau_s, dtype=np.float64)
    return np.asarray(np.sqrt(basis_of(t)[:, TERMS.index(name)]) * value, dtype=np.float64)


@dataclass(frozen=True)
class ReadOff:
    """Where a fitted term is read off its asymptote: (tau_s, adev) in s and the rate's units."""

    name: str
    value: float
    tau_s: float
    adev: float


def read_off(name: str, value: float, tau_range_s: tuple[float, float] | None) -> ReadOff:
    """The read-off point of a term: Q, N, K, R at their IEEE 952 taus; B at the geometric middle of the range
    where it dominates (1 s without one), at 0.6643 B."""
    if name == "B":
        tau = math.sqrt(tau_range_s[0] * tau_range_s[1]) if tau_range_s else 1.0
        return ReadOff(name, value, tau, FLAT_FACTOR * value)
    tau = READ_OFF_TAU_S[name]
    return ReadOff(name, value, tau, float(term_adev(name, value, [tau])[0]))


def model_misfit(
    curve: AllanCurve, model_adev: npt.ArrayLike, *, min_points: int = 3, min_ratio: float = 1.0
) -> list[tuple[float, float]]:
    """The tau ranges (s) where the model lies outside the curve's 95% interval, and off the curve by more
    than the factor min_ratio, at `min_points` or more consecutive taus: where the model does not follow the
    data."""
    model = np.asarray(model_adev, dtype=np.float64)
    ratio = model / np.maximum(curve.adev, 1e-300)
    far = (ratio > min_ratio) | (ratio < 1.0 / min_ratio)
    outside = ((model < curve.lo) | (model > curve.hi)) & far
    runs: list[tuple[float, float]] = []
    start = None
    for i, flag in enumerate([*outside.tolist(), False]):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            if i - start >= min_points:
                runs.append((float(curve.tau_s[start]), float(curve.tau_s[i - 1])))
            start = None
    return runs


def every_m(n_samples: int, *, max_fraction: float = 0.25) -> I64:
    """Every cluster size m from 1 to max_fraction * n_samples."""
    return np.arange(1, max(1, int(n_samples * max_fraction)) + 1, dtype=np.int64)


def overlapping_avar_every(rate: npt.ArrayLike, ts_s: float, top_m: int | None = None) -> tuple[I64, F64]:
    """The overlapping Allan variance of one rate record (N,) at every m = 1 .. top_m (default N / 4): (m, avar),
    both (top_m,). By FFT (calib/allan_sums.py): O(N log^2 N) instead of O(N top_m)."""
    y = np.asarray(rate, dtype=np.float64).ravel()
    ms = every_m(y.size) if top_m is None else np.arange(1, top_m + 1, dtype=np.int64)
    sums = every_second_difference_sum(conditioned_phase(y, ts_s), int(ms[-1]))
    tau = ms * ts_s
    return ms, np.asarray(sums / (2.0 * tau * tau * (y.size + 1 - 2 * ms)), dtype=np.float64)
