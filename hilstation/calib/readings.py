"""Which reading of an Allan curve's longest taus the record supports: flicker, rate random walk, or neither
seen (pure numpy/scipy; docs/calibration-statistics.md, "Flicker or random walk").

What the longest clusters show above white noise (the excess) is flicker (flat, slope 0) or rate random walk
(rising, slope +1/2). The two extrapolate differently to the record's length, where the bias's uncertainty
lives: flicker's part of the mean's variance stays the Allan variance's level, the walk's is four times what
the longest tau (T / 4) shows. A few independent clusters cannot tell them apart, and where they cannot the
interval must hold under the reading that gives the wider one.

The evidence is a likelihood ratio of the curve under nested fits (each Allan variance a scaled chi-square on
its EDF, the log-likelihood divided by the points per octave, as the posterior of calib/noise_posterior.py):
- the excess: Q, N, B, K against Q and N alone;
- flicker told apart: Q, N, B, K against Q, N, K (the excess cannot all be a random walk).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.special import chdtri

from hilstation.calib.allan import TERMS, AllanCurve, basis_of, edf_overlapping, weighted_nnls

F64 = npt.NDArray[np.float64]

# Log-likelihood ratios, calibrated on records of known truth (tests/calib/test_bias_readings.py): flicker is
# told apart when the curve is FLICKER_EVIDENCE more likely with B than with a random walk alone (a record
# that is white noise and a random walk only gets it on about 3% of its axes); an excess is seen when the
# curve is EXCESS_EVIDENCE more likely with the slow terms than with white noise alone.
FLICKER_EVIDENCE = 3.0
EXCESS_EVIDENCE = 5.0


class BiasReading(enum.Enum):
    """What the bias interval assumes the slow part of the noise is (the record's gyro axis says it)."""

    FLICKER = "flicker"  # the excess is told apart as flicker: the posterior over B and K, scale-invariant prior
    EITHER = "flicker or random walk"  # an excess whose slope is not told: the wider of the two readings
    HIDDEN_WALK = "random walk hidden under white noise"  # no excess seen: K as large as the curve allows


@dataclass(frozen=True)
class Evidence:
    """The log-likelihood ratios of the curve (tempered, see the module's docstring)."""

    excess: float  # Q, N, B, K against Q, N
    flicker: float  # Q, N, B, K against Q, N, K

    @property
    def reading(self) -> BiasReading:
        if self.flicker > FLICKER_EVIDENCE:
            return BiasReading.FLICKER
        if self.excess > EXCESS_EVIDENCE:
            return BiasReading.EITHER
        return BiasReading.HIDDEN_WALK


def points_per_octave(tau_s: F64) -> float:
    """How many of the curve's taus lie in an octave: neighbouring overlapping clusters are nearly the same
    data, so each point's log-likelihood counts 1 / this."""
    if tau_s.size < 2:
        return 1.0
    return max(1.0, (tau_s.size - 1) / max(math.log2(float(tau_s[-1] / tau_s[0])), 1e-9))


def log_likelihood(curve: AllanCurve, model_avar: F64) -> float:
    """Tempered log-likelihood of the curve's Allan variances (squared rate units) under model_avar (same shape),
    up to a constant."""
    shape = curve.edf / (2 * points_per_octave(curve.tau_s))
    model = np.maximum(model_avar, 1e-300)
    return float(np.sum(shape * (-np.log(model) - curve.adev**2 / model)))


def _coefficients(curve: AllanCurve, names: str) -> F64:
    """The weighted fit of the terms in names (e.g. "QNB") to the curve: their variance coefficients."""
    idx = [TERMS.index(t) for t in names]
    return weighted_nnls(basis_of(curve.tau_s)[:, idx], curve.adev**2, curve.edf)


def _fit(curve: AllanCurve, names: str) -> F64:
    """The Allan variance of the weighted fit of the terms in names, at the curve's taus."""
    idx = [TERMS.index(t) for t in names]
    return np.asarray(basis_of(curve.tau_s)[:, idx] @ _coefficients(curve, names), dtype=np.float64)


def evidence(curve: AllanCurve) -> Evidence:
    """How strongly the curve shows an excess over white noise, and flicker in it."""
    joint = log_likelihood(curve, _fit(curve, "QNBK"))
    return Evidence(
        excess=joint - log_likelihood(curve, _fit(curve, "QN")),
        flicker=joint - log_likelihood(curve, _fit(curve, "QNK")),
    )


@dataclass(frozen=True)
class TwoReadings:
    """The curve fitted as white noise plus flicker alone and as white noise plus a random walk alone: what the
    excess would be under each reading."""

    flicker: F64  # variance coefficients of Q, N, B
    walk: F64  # variance coefficients of Q, N, K
    duration_s: float
    ts_s: float

    @property
    def b(self) -> float:
        """B (rate units) if the excess is all flicker."""
        return math.sqrt(float(self.flicker[2]))

    @property
    def k(self) -> float:
        """K (rate units / sqrt(s)) if the excess is all a random walk."""
        return math.sqrt(float(self.walk[2]))

    def record_that_tells_s(self) -> float | None:
        """How long a record would tell the two apart (s), or None beyond 1,000 times this one: the shortest
        record whose longest tau (a quarter of it) puts the two fits further apart than one Allan point's 95%
        interval there."""
        for factor in 2.0 ** np.arange(1, 11):
            t_s = self.duration_s * float(factor)
            tau = t_s / 4
            row = basis_of(np.array([tau]))[0]
            m_f = float(row[[TERMS.index(t) for t in "QNB"]] @ self.flicker)
            m_k = float(row[[TERMS.index(t) for t in "QNK"]] @ self.walk)
            if min(m_f, m_k) <= 0:
                continue
            m = np.array([int(tau / self.ts_s)])
            n_phase = int(t_s / self.ts_s) + 1
            edf = float(np.min([edf_overlapping(n_phase, m, np.array([a]))[0] for a in (0, -2)]))
            spread = float(chdtri(edf, 0.025) / chdtri(edf, 0.975))  # the 95% interval's upper / lower factor
            if abs(math.log(m_k / m_f)) > math.log(spread):
                return t_s
        return None


def two_readings(curve: AllanCurve) -> TwoReadings:
    """The curve's flicker-only and walk-only fits (each with Q and N)."""
    return TwoReadings(
        _coefficients(curve, "QNB"), _coefficients(curve, "QNK"), curve.n_samples * curve.ts_s, curve.ts_s
    )


__all__ = [
    "EXCESS_EVIDENCE",
    "FLICKER_EVIDENCE",
    "BiasReading",
    "Evidence",
    "TwoReadings",
    "evidence",
    "log_likelihood",
    "points_per_octave",
    "two_readings",
]
