"""Three populations of one-hour gyro records of known truth, for the bias interval's readings (issue 33).

Each axis: white noise N (10^-2.5..10^-1.5 deg/s/sqrt(Hz), 0.2-1.9 deg/sqrt(h)), rounded to the ITG-3200's LSB,
plus, by population:
- flicker: flicker B 10^-3.5..10^-2.3 deg/s (1.1-18 deg/h) and a random walk K 10^-6..10^-4 deg/s/sqrt(s), the
  known-truth population of issue 13 (tests/calib/test_known_truth.py) at one hour;
- walk: a random walk only (no flicker at all), K 10^-5.5..10^-3.7 deg/s/sqrt(s), kept where K's term of the
  mean's variance (K^2 T / 3) is at least three times the white noise's (N^2 / T);
- mixed: flicker and a random walk, both terms of the mean's variance within a factor 3 of the largest.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np
import numpy.typing as npt

from hilstation.calib.gyro import GyroAxis, gyro_axes
from tests.calib.truth import GyroTruth, gyro_axis

TS_S = 0.01
LSB_PER_DPS = 14.375
DURATION_S = 3600.0
FLICKER_AVAR = 2 * math.log(2) / math.pi


def mean_terms(t: GyroTruth, duration_s: float = DURATION_S) -> tuple[float, float, float]:
    """The white, flicker and random-walk terms of the variance of a duration_s-long mean, (deg/s)^2."""
    return t.n_total**2 / duration_s, FLICKER_AVAR * t.b**2, t.k**2 * duration_s / 3


def _flicker(rng: np.random.Generator) -> GyroTruth:
    return _truth(rng, b=10 ** rng.uniform(-3.5, -2.3), k=10 ** rng.uniform(-6, -4))


def _walk(rng: np.random.Generator) -> GyroTruth:
    while True:
        t = _truth(rng, b=0.0, k=10 ** rng.uniform(-5.5, -3.7))
        white, _, walk = mean_terms(t)
        if walk >= 3 * white:
            return t


def _mixed(rng: np.random.Generator) -> GyroTruth:
    while True:
        t = _truth(rng, b=10 ** rng.uniform(-3.5, -2.3), k=10 ** rng.uniform(-5.5, -3.7))
        terms = mean_terms(t)
        if min(terms[1], terms[2]) >= max(terms) / 3:
            return t


def _truth(rng: np.random.Generator, *, b: float, k: float) -> GyroTruth:
    n = 10 ** rng.uniform(-2.5, -1.5)
    return GyroTruth(float(rng.uniform(-1, 1)), n=float(n), b=float(b), k=float(k), lsb_per_dps=LSB_PER_DPS, ts_s=TS_S)


DRAW: dict[str, Callable[[np.random.Generator], GyroTruth]] = {"flicker": _flicker, "walk": _walk, "mixed": _mixed}


def records(kind: str, seed: int, count: int) -> Iterator[tuple[npt.NDArray[np.float64], list[GyroTruth]]]:
    """`count` one-hour records of three independent axes each: the rates (deg/s, shape (360000, 3)) and each
    axis's truth."""
    rng = np.random.default_rng(seed)
    n = round(DURATION_S / TS_S)
    for _ in range(count):
        truths = [DRAW[kind](rng) for _ in range(3)]
        yield np.column_stack([gyro_axis(t, n, rng) for t in truths]), truths


def population(kind: str, seed: int, count: int) -> list[tuple[GyroAxis, GyroTruth]]:
    """`count` one-hour records of three independent axes each, calibrated as hilstation calibrates."""
    out: list[tuple[GyroAxis, GyroTruth]] = []
    for rates, truths in records(kind, seed, count):
        out += list(zip(gyro_axes(rates, TS_S, LSB_PER_DPS), truths, strict=True))
    return out


def figures(axes: list[tuple[GyroAxis, GyroTruth]]) -> tuple[float, float, float]:
    """Coverage of the true bias, median half-width / correct, and the share below half the correct width."""
    hits = np.array([abs(g.bias_dps - t.bias_dps) <= g.bias_ci95_dps for g, t in axes])
    ratio = np.array([g.bias_ci95_dps / t.bias_ci95(DURATION_S) for g, t in axes])
    return float(hits.mean()), float(np.median(ratio)), float(np.mean(ratio < 0.5))
