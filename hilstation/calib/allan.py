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

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import nnls
from scipy.special import chdtri  # chi2.ppf(q, df) = chdtri(df, 1 - q), without loading scipy.stats

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

BI_FACTOR = math.sqrt(2 * math.log(2) / math.pi)  # 0.6643: the flat part of the curve is 0.6643 B
TERMS = ("Q", "N", "B", "K", "R")
_SLOPE = {"Q": -1.0, "N": -0.5, "B": 0.0, "K": 0.5, "R": 1.0}


def log_spaced_m(n_samples: int, *, per_decade: int = 10, max_fraction: float = 0.25) -> I64:
    """Cluster sizes m from 1 to max_fraction * n_samples, log-spaced, unique."""
    top = max(1, int(n_samples * max_fraction))
    count = max(2, int(math.log10(top) * per_decade) + 1) if top > 1 else 1
    return np.unique(np.round(np.logspace(0, math.log10(top), count)).astype(np.int64))


def overlapping_avar(rate: npt.ArrayLike, ts_s: float, m: npt.ArrayLike) -> F64:
    """Overlapping Allan variance of rate (shape (N,) or (N, axes)) at tau = m * ts_s; shape (len(m), axes...)."""
    y = np.asarray(rate, dtype=np.float64)
    flat = y.reshape(y.shape[0], -1)
    n_phase = flat.shape[0] + 1
    ms = np.asarray(m, dtype=np.int64)
    out = np.empty((ms.size, flat.shape[1]))
    theta = np.zeros(n_phase)
    for j in range(flat.shape[1]):  # one contiguous phase array per axis: the differences stream through cache
        np.cumsum(flat[:, j], out=theta[1:])
        theta[1:] *= ts_s
        for i, mi in enumerate(ms):
            if mi < 1 or 2 * mi >= n_phase:
                raise ValueError(f"m = {mi} needs at least {2 * mi + 1} phase points, have {n_phase}")
            d = theta[2 * mi :] - 2.0 * theta[mi : n_phase - mi]
            d += theta[: n_phase - 2 * mi]
            tau = mi * ts_s
            out[i, j] = np.dot(d, d) / (2.0 * tau * tau * (n_phase - 2 * mi))
    return out.reshape((ms.size, *y.shape[1:]))


def edf_simple(n_phase: int, m: int, alpha: int) -> float:
    """Equivalent degrees of freedom of an overlapping Allan variance (NIST SP 1065, Table 5).

    alpha is the frequency-noise power-law exponent: +2 white PM, +1 flicker PM, 0 white FM,
    -1 flicker FM, -2 random-walk FM. n_phase is the number of phase points.
    """
    n, mf = float(n_phase), float(m)
    if alpha == 2:
        edf = (n + 1) * (n - 2 * mf) / (2 * (n - mf))
    elif alpha == 1:
        edf = math.exp(math.sqrt(math.log((n - 1) / (2 * mf)) * math.log((2 * mf + 1) * (n - 1) / 4)))
    elif alpha == 0:
        edf = (3 * (n - 1) / (2 * mf) - 2 * (n - 2) / n) * 4 * mf * mf / (4 * mf * mf + 5)
    elif alpha == -1:
        edf = 2 * (n - 2) / (2.3 * n - 4.9) if m == 1 else 5 * n * n / (4 * mf * (n + 3 * mf))
    else:
        edf = (n - 2) / (mf * (n - 3) ** 2) * ((n - 1) ** 2 - 3 * mf * (n - 1) + 4 * mf * mf)
    return max(edf, 1.0)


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


def local_alpha(tau_s: F64, adev: F64, *, half_width: int = 2) -> I64:
    """Power-law noise type at each tau, from the slope of log(adev) vs log(tau) over 2*half_width+1 points.

    A straight-line fit over neighbours, not a two-point difference: at long tau the curve is noisy, and a
    spurious steep slope would call it white phase noise, whose degrees of freedom do not fall with m.
    """
    n = tau_s.size
    if n < 3:
        return np.zeros(n, dtype=np.int64)
    lx, ly = np.log(tau_s), np.log(np.maximum(adev, 1e-300))
    slope = np.empty(n)
    for i in range(n):
        lo, hi = max(0, i - half_width), min(n, i + half_width + 1)
        slope[i] = np.polyfit(lx[lo:hi], ly[lo:hi], 1)[0] if hi - lo >= 2 else -0.5
    return np.clip(np.round(-2 * slope - 1), -2, 2).astype(np.int64)


def allan_curves(rate: npt.ArrayLike, ts_s: float, m: npt.ArrayLike | None = None) -> list[AllanCurve]:
    """Allan deviation curves, one per column of rate (shape (N,) or (N, axes))."""
    y = np.asarray(rate, dtype=np.float64)
    flat = y.reshape(y.shape[0], -1)
    ms = log_spaced_m(flat.shape[0]) if m is None else np.asarray(m, dtype=np.int64)
    avar = overlapping_avar(flat, ts_s, ms).reshape(ms.size, -1)
    tau = np.asarray(ms * ts_s, dtype=np.float64)
    curves = []
    n_phase = flat.shape[0] + 1
    for j in range(flat.shape[1]):
        adev = np.asarray(np.sqrt(avar[:, j]), dtype=np.float64)
        alpha = local_alpha(tau, adev)
        edf = np.array([edf_simple(n_phase, int(mi), int(a)) for mi, a in zip(ms, alpha, strict=True)])
        edf = np.minimum(edf, 1.5 * (n_phase - 1) / ms)  # never more than the overlapping clusters support
        lo = adev * np.sqrt(edf / chdtri(edf, 0.025))
        hi = adev * np.sqrt(edf / chdtri(edf, 0.975))
        curves.append(AllanCurve(tau, adev, lo, hi, edf, flat.shape[0], ts_s))
    return curves


@dataclass(frozen=True)
class NoiseTerm:
    """A fitted term where the curve supports it; `value` is None when its slope region is not reached."""

    name: str
    value: float | None  # in the rate's units: Q [u*s], N [u*sqrt(s)], B [u], K [u/sqrt(s)], R [u/s]
    tau_range_s: tuple[float, float] | None  # where the term dominates the fitted model
    note: str


@dataclass(frozen=True)
class NoiseFit:
    terms: dict[str, NoiseTerm]
    coefficients: dict[str, float]  # the raw NNLS fit, supported or not
    min_adev: float
    min_tau_s: float

    def model_adev(self, tau_s: npt.ArrayLike) -> F64:
        """The fitted model (all fitted terms) at tau_s."""
        t = np.asarray(tau_s, dtype=np.float64)
        return np.asarray(np.sqrt(_basis(t) @ np.array([self.coefficients[k] ** 2 for k in TERMS])), dtype=np.float64)


def _basis(tau: F64) -> F64:
    return np.column_stack([3 / tau**2, 1 / tau, np.full_like(tau, 2 * math.log(2) / math.pi), tau / 3, tau**2 / 2])


def fit_noise(curve: AllanCurve, *, min_decades: float = 0.5) -> NoiseFit:
    """Fit the five IEEE 952 terms by non-negative least squares on the Allan variance.

    Each point is weighted by its confidence interval. A term is reported only if it dominates the model
    (more than half its variance) over at least `min_decades` of tau; otherwise its value is None and the
    note says that the curve does not reach its region.
    """
    tau, adev = curve.tau_s, curve.adev
    # relative residuals; points known better than 10% count equally (else the few shortest taus, with their
    # huge degrees of freedom, decide everything and Q and N trade off there), noisier long taus count less
    rel = np.maximum((curve.hi - curve.lo) / (2 * adev), 0.1)
    weight = 1.0 / (adev**2 * rel)
    basis = _basis(tau)
    coef, _ = nnls(basis * weight[:, None], adev**2 * weight)
    contributions = basis * coef
    total = contributions.sum(axis=1)
    i_min = int(np.argmin(adev))
    terms: dict[str, NoiseTerm] = {}
    for k, name in enumerate(TERMS):
        share = contributions[:, k] / np.maximum(total, 1e-300)
        span = _longest_run(np.log10(tau), share > 0.5)
        if span is not None and span[1] - span[0] >= min_decades:
            # read the term off its own slope, where it carries most of the variance (the joint fit only
            # decides where that is: neighbouring terms leak into each other in a joint least squares)
            core = (share > 0.8) if np.count_nonzero(share > 0.8) >= 3 else (share > 0.5)
            value = _slope_readout(name, tau[core], adev[core], curve.edf[core])
            terms[name] = NoiseTerm(
                name,
                value,
                (10 ** span[0], 10 ** span[1]),
                f"read on the slope {_SLOPE[name]:+g} line where it dominates",
            )
        else:
            where = "beyond the longest tau" if _SLOPE[name] > 0 else "below the shortest tau"
            if name == "B":
                where = "between the slopes, never flat for half a decade"
            terms[name] = NoiseTerm(name, None, None, f"slope {_SLOPE[name]:+g} region not reached ({where})")
    return NoiseFit(
        terms,
        {n: math.sqrt(c) if c > 0 else 0.0 for n, c in zip(TERMS, coef, strict=True)},
        float(adev[i_min]),
        float(tau[i_min]),
    )


_READOUT = {  # adev as a function of tau for a lone term, inverted: the term from one (tau, adev) point
    "Q": lambda t, a: a * t / math.sqrt(3.0),
    "N": lambda t, a: a * np.sqrt(t),
    "B": lambda t, a: a / BI_FACTOR,
    "K": lambda t, a: a * np.sqrt(3.0 / t),
    "R": lambda t, a: a * math.sqrt(2.0) / t,
}


def _slope_readout(name: str, tau: F64, adev: F64, edf: F64) -> float:
    """The term's value from points on its slope: an EDF-weighted mean in log space (the flat B: the minimum)."""
    if name == "B":
        return float(np.min(adev) / BI_FACTOR)
    values = np.log(_READOUT[name](tau, adev))
    return float(np.exp(np.average(values, weights=edf)))


def _longest_run(x: F64, mask: npt.NDArray[np.bool_]) -> tuple[float, float] | None:
    best: tuple[float, float] | None = None
    start = None
    for i, flag in enumerate([*mask.tolist(), False]):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            run = (float(x[start]), float(x[i - 1]))
            if best is None or run[1] - run[0] > best[1] - best[0]:
                best = run
            start = None
    return best
