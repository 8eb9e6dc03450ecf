"""The 95% interval of a record-long mean rate under the fitted noise model with the fit's own uncertainty:
what an Allan curve tells of the slow terms B and K, as a posterior over a grid (pure numpy/scipy).

The mean of a still record of length T misses the bias by e, and under a noise model with terms Q, N, B, K
var(e) = 3 Q^2 / T^2 + N^2 / T + (2 ln 2 / pi) B^2 + K^2 T / 3, the model's Allan variance at tau = T
(docs/calibration-statistics.md). The curve pins Q and N (thousands of degrees of freedom at short taus) but
B and K only as far as its longest clusters reach, and T is four times the longest tau: what var(e) is, is
an extrapolation the curve knows only loosely, and the least-squares fit's zero for a term the curve barely
shows is not a claim that the term is absent.

So the interval is the posterior predictive one: e is normal given (B, K); B and K range over a grid, each
point weighted by how likely the measured curve is under it times a scale-invariant prior over PRIOR_DECADES
decades below the largest value the curve allows (its 95% upper limits read on the EDF of the noise type that
gives the fewest). Each Allan point is a scaled chi-square on its EDF, the log-likelihood divided by the
points per octave because neighbouring overlapping clusters are nearly the same data. Q and N are held at
the fit. The half-width is where the mixture of normals holds 95%.

Which reading of the longest taus the record supports (calib/readings.py) decides what the interval assumes
(`bias_interval`): flicker told apart, that posterior; an excess whose slope is not told, the wider of it and
the random-walk reading; no excess at all, a random walk as large as the curve allows (Jeffreys' prior for K:
a record cannot tell a walk hidden under white noise from none, and such a walk can double the mean's error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.special import chdtri, erf

from hilstation.calib.allan import FLICKER_AVAR, AllanCurve
from hilstation.calib.readings import BiasReading, Evidence, evidence, points_per_octave

F64 = npt.NDArray[np.float64]

GRID = 48  # points per term, log-spaced
PRIOR_DECADES = 4.0  # in the amplitude: below 1e-4 of its largest allowed value a term no longer moves var(e)
BOUND_MARGIN = 1.5  # the grid reaches past the curve's 95% upper limits, where the likelihood has fallen off
HIDDEN_DECADES = 8.0  # Jeffreys' prior for a hidden walk: its weight vanishes below, no cut needed
# A hidden walk would show only in the last octaves, whose clusters are nearly all the same data: there the
# log-likelihood counts 1 / (points per octave)^1.5. Calibrated on records of white noise and a random walk
# (tests/calib/test_bias_readings.py): at 1 (the other readings' tempering) 2.7% of them got less than half
# the correct width, at 1.5 about 1.5%.
HIDDEN_TEMPERING = 1.5


def bounds(curve: AllanCurve) -> tuple[float, float]:
    """The largest B and K (rate units, rate units / sqrt(s)) the curve allows, with BOUND_MARGIN."""
    # upper limits on the floor EDF: a last point of a random walk that came out low reads as white noise (more
    # EDF), and its upper limit would bound K below the truth
    hi2 = curve.adev**2 * curve.edf_floor / chdtri(curve.edf_floor, 0.975)
    b_max = BOUND_MARGIN * math.sqrt(float(np.min(hi2)) / FLICKER_AVAR)
    k_max = BOUND_MARGIN * math.sqrt(float(np.min(3 * hi2 / curve.tau_s)))
    return b_max, k_max


def _prior_span(top: float) -> F64:
    return np.asarray(top * np.logspace(-PRIOR_DECADES, 0.0, GRID), dtype=np.float64)


def posterior_weights(
    curve: AllanCurve, q2: float, n2: float, b: F64 | None = None, k: F64 | None = None
) -> tuple[F64, F64, F64]:
    """The grid of B^2 and K^2 (shape (len(b), len(k)), squared rate units and squared rate units per second)
    and each point's posterior weight (same shape, sums to 1), for the log-spaced B and K values b and k
    (default: PRIOR_DECADES below the bounds), Q^2 and N^2 given."""
    return _weights(curve, q2, n2, b, k, jeffreys_k=False)


def _weights(
    curve: AllanCurve, q2: float, n2: float, b: F64 | None, k: F64 | None, *, jeffreys_k: bool
) -> tuple[F64, F64, F64]:
    tau, avar = curve.tau_s, curve.adev**2
    b_max, k_max = bounds(curve)
    b = _prior_span(b_max) if b is None else b
    if k is None:
        k = k_max * np.logspace(-HIDDEN_DECADES, 0.0, 2 * GRID) if jeffreys_k else _prior_span(k_max)
    b2, k2 = np.meshgrid(b**2, k**2, indexing="ij")
    model = (3 * q2 / tau**2 + n2 / tau)[None, None, :] + FLICKER_AVAR * b2[..., None] + k2[..., None] * (tau / 3)
    model = np.maximum(model, 1e-300)
    shape = curve.edf / (2 * points_per_octave(tau) ** (HIDDEN_TEMPERING if jeffreys_k else 1.0))
    log_w = np.sum(shape * (-np.log(model) - avar / model), axis=-1)
    # the grid is log-spaced: uniform weights are the 1/B, 1/K prior; Jeffreys' for K is the square root of its
    # Fisher information, times K^2 for the log spacing (flat in K^2 where K is lost in the other terms)
    if jeffreys_k:
        info = np.sum(shape * (tau / 3) ** 2 / model**2, axis=-1)
        log_w = log_w + 0.5 * np.log(np.maximum(info, 1e-300)) + np.log(np.maximum(k2, 1e-300))
    w = np.exp(log_w - log_w.max())
    return b2, k2, np.asarray(w / w.sum(), dtype=np.float64)


def mean_half_width(
    curve: AllanCurve,
    q2: float,
    n2: float,
    duration_s: float,
    *,
    level: float = 0.95,
    b: F64 | None = None,
    k: F64 | None = None,
) -> float:
    """Half-width (rate units) of the `level` interval of a duration_s-long mean about the bias; q2, n2 the
    fitted Q^2 and N^2; b, k log-spaced grids of B and K for another prior (posterior_weights)."""
    return mixture_half_width(posterior_weights(curve, q2, n2, b, k), q2, n2, duration_s, level)


def mixture_half_width(grid: tuple[F64, F64, F64], q2: float, n2: float, duration_s: float, level: float) -> float:
    """Half-width (rate units) of the `level` interval of a duration_s-long mean whose error is normal given
    (B^2, K^2) and the grid's points weigh as given: grid = (B^2, K^2, weights), arrays of one shape, in squared
    rate units, squared rate units per second and summing to 1; q2, n2 the fitted Q^2 and N^2."""
    b2, k2, w = grid
    t = float(duration_s)
    var = (3 * q2 / t**2 + n2 / t + FLICKER_AVAR * b2 + k2 * t / 3).ravel()
    weights = w.ravel()
    keep = weights > 1e-12 * weights.max()
    var, weights = var[keep], weights[keep] / weights[keep].sum()
    if float(var.max()) <= 0.0:
        return 0.0
    sd = np.sqrt(np.maximum(var, 1e-300))
    lo, hi = 0.0, 10.0 * float(sd.max())
    for _ in range(80):  # bisection on the mixture's two-sided coverage, which rises monotonically
        mid = (lo + hi) / 2
        if float(np.dot(weights, erf(mid / (math.sqrt(2) * sd)))) < level:
            lo = mid
        else:
            hi = mid
    return hi


@dataclass(frozen=True)
class BiasInterval:
    """The 95% half-width of a record-long mean (rate units), the reading it assumes, and the evidence."""

    half_width: float
    reading: BiasReading
    evidence: Evidence


def bias_interval(curve: AllanCurve, q2: float, n2: float, duration_s: float, *, level: float = 0.95) -> BiasInterval:
    """The interval of a duration_s-long mean under the reading of the longest taus the curve supports
    (calib/readings.py): the posterior over B and K where flicker is told apart; the wider of that and the
    random-walk reading (B = 0) where an excess shows but its slope is not told; the wider of that and a walk
    as large as the curve allows (Jeffreys' prior for K) where no excess shows."""
    seen = evidence(curve)
    reading = seen.reading
    both = mixture_half_width(posterior_weights(curve, q2, n2), q2, n2, duration_s, level)
    if reading is BiasReading.FLICKER:
        return BiasInterval(both, reading, seen)
    if reading is BiasReading.EITHER:
        walk = mixture_half_width(posterior_weights(curve, q2, n2, b=np.zeros(1)), q2, n2, duration_s, level)
        return BiasInterval(max(both, walk), reading, seen)
    hidden = mixture_half_width(_weights(curve, q2, n2, None, None, jeffreys_k=True), q2, n2, duration_s, level)
    return BiasInterval(max(both, hidden), reading, seen)
