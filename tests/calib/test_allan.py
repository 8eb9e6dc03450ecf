"""Allan deviation and noise terms on data whose truth is known, and against allantools."""

from __future__ import annotations

import allantools
import numpy as np
import pytest
from scipy.special import chdtri

from hilstation.calib.allan import (
    _longest_run,
    allan_curves,
    chi2_interval,
    fit_noise,
    log_spaced_m,
    overlapping_avar,
)
from tests.calib.truth import GyroTruth, gyro_axis

TS = 0.01


def white_plus_rrw(n: int, arw: float, rrw: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(0, arw / np.sqrt(TS), n) + np.cumsum(rng.normal(0, rrw * np.sqrt(TS), n))


@pytest.mark.parametrize("seed", [1, 2])
def test_matches_allantools_to_1e9(seed: int) -> None:
    y = white_plus_rrw(200_000, 0.005, 1e-4, seed) + 0.3
    m = log_spaced_m(y.size)
    ours = np.sqrt(overlapping_avar(y, TS, m))
    taus, adev, _, _ = allantools.oadev(y, rate=1 / TS, data_type="freq", taus=m * TS)
    assert np.allclose(taus, m * TS)
    assert np.max(np.abs(ours - adev) / adev) < 1e-9


def test_white_noise_arw_within_5_percent() -> None:
    arw = 0.0045  # deg/sqrt(s)
    fit = fit_noise(allan_curves(white_plus_rrw(360_000, arw, 0.0, 3), TS)[0])
    n = fit.terms["N"].value
    assert n is not None and abs(n / arw - 1) < 0.05
    assert fit.terms["K"].value is None and "not reached" in fit.terms["K"].note


def test_rate_random_walk_recovered() -> None:
    arw, rrw = 0.004, 3e-4
    fit = fit_noise(allan_curves(white_plus_rrw(360_000, arw, rrw, 4), TS)[0])
    n, k = fit.terms["N"].value, fit.terms["K"].value
    assert n is not None and abs(n / arw - 1) < 0.05
    assert k is not None and abs(k / rrw - 1) < 0.25  # few independent long-tau clusters in one hour
    ci = fit.terms["K"].ci95
    assert ci is not None and ci[0] <= rrw <= ci[1]
    assert fit.terms["K"].tau_range_s is not None and fit.terms["K"].tau_range_s[0] > 10


def test_confidence_intervals_cover_white_noise_truth() -> None:
    arw = 0.005
    inside = []
    for seed in range(10):
        c = allan_curves(white_plus_rrw(60_000, arw, 0.0, 10 + seed), TS)[0]
        truth = arw / np.sqrt(c.tau_s)
        inside.append(np.mean((c.lo <= truth) & (truth <= c.hi)))
    assert np.mean(inside) > 0.85  # 95% intervals: most points of most runs cover the truth


def test_bias_instability_of_exact_flicker_within_20_percent() -> None:
    # flicker of known B under white noise; read jointly, not off the minimum (which white noise lifts)
    truth = GyroTruth(0.0, n=0.003, b=0.002)
    rng = np.random.default_rng(5)
    errors = []
    for _ in range(8):
        fit = fit_noise(allan_curves(gyro_axis(truth, 360_000, rng), TS)[0])
        b = fit.terms["B"].value
        assert b is not None and fit.terms["B"].tau_range_s is not None
        errors.append(b / truth.b - 1)
    assert abs(float(np.median(errors))) < 0.1 and max(abs(e) for e in errors) < 0.4
    assert fit.min_adev > 0.6643 * truth.b  # the minimum holds white noise too: B = min / 0.664 reads high


def test_the_interval_factors_equal_scipys_chi_square_quantiles() -> None:
    """chi2_interval takes dof >= 1 from a Chebyshev series (90,000 taus would cost 60 ms of chdtri): it must
    give chdtri's factors everywhere, below 1 dof too, for arrays of any shape and for a scalar."""
    dof = np.concatenate([np.linspace(0.05, 12, 5_000), np.geomspace(12, 1e9, 20_000)])
    lo, hi = chi2_interval(dof)
    np.testing.assert_allclose(lo, dof / chdtri(dof, 0.025), rtol=1e-13)
    np.testing.assert_allclose(hi, dof / chdtri(dof, 0.975), rtol=1e-13)
    lo2, hi2 = chi2_interval(dof[:24].reshape(2, 3, 4))
    assert lo2.shape == hi2.shape == (2, 3, 4)
    np.testing.assert_array_equal(lo2.reshape(-1), lo[:24])
    lo1, hi1 = chi2_interval(7.5)
    assert float(lo1) == pytest.approx(7.5 / chdtri(7.5, 0.025), rel=1e-13)
    assert float(hi1) == pytest.approx(7.5 / chdtri(7.5, 0.975), rel=1e-13)


@pytest.mark.parametrize("segments", [None, [(0, 1001), (1500, 3000)], [(0, 1000), (1000, 1003), (1200, 2999)]])
def test_every_tau_curves_equal_the_curves_at_those_taus(segments: list[tuple[int, int]] | None) -> None:
    """allan_curves(..., "every") sums by FFT what the compiled pass sums at each m: the same deviations and
    intervals for every tau, whole or in segments, for each column; and allantools' on a whole record."""
    rate = np.random.default_rng(4).normal(0.0, 0.05, (3000, 2)) + np.linspace(0, 0.02, 3000)[:, None]
    every = allan_curves(rate, TS, "every", segments=segments)
    ms = np.arange(1, every[0].tau_s.size + 1)
    np.testing.assert_allclose(every[0].tau_s, ms * TS)
    at = allan_curves(rate, TS, ms, segments=segments)
    for e, a in zip(every, at, strict=True):
        np.testing.assert_allclose(e.adev, a.adev, rtol=1e-9)
        np.testing.assert_allclose(e.lo, a.lo, rtol=1e-9)
        np.testing.assert_allclose(e.hi, a.hi, rtol=1e-9)
    if segments is None:
        _taus, adev, _err, _n = allantools.oadev(rate[:, 1], rate=1 / TS, data_type="freq", taus=ms * TS)
        np.testing.assert_allclose(every[1].adev, adev, rtol=1e-9)


def test_the_longest_run_is_the_first_of_the_widest_spans() -> None:
    """_longest_run (where a term dominates the fitted model) is vectorised for every-tau curves of tens of
    thousands of points: it must pick what a walk over the points picks, ties to the first, on any mask."""

    def walk(x: np.ndarray, mask: np.ndarray) -> tuple[float, float] | None:
        best, start = None, None
        for i, flag in enumerate([*mask.tolist(), False]):
            if flag and start is None:
                start = i
            elif not flag and start is not None:
                run = (float(x[start]), float(x[i - 1]))
                if best is None or run[1] - run[0] > best[1] - best[0]:
                    best = run
                start = None
        return best

    rng = np.random.default_rng(8)
    for _ in range(3_000):
        n = int(rng.integers(0, 30))
        x = np.round(np.sort(rng.normal(size=n)), int(rng.integers(0, 3)))  # rounded: equal spans happen
        mask = rng.random(n) < rng.random()
        assert _longest_run(x, mask) == walk(x, mask), (x, mask)
