"""The Allan variance's fast sums against direct ones and allantools: the compiled per-m pass, and every m by
FFT, on records that make the FFT's expansion cancel hard (a large mean, rate random walk, a ramp)."""

from __future__ import annotations

import allantools
import numpy as np
import pytest

from hilstation.calib.allan import overlapping_avar, overlapping_avar_every
from hilstation.calib.allan_sums import conditioned_phase, every_second_difference_sum, second_difference_sums

TS = 0.01


def _direct(theta: np.ndarray, ms: np.ndarray) -> np.ndarray:
    p = theta.size
    return np.array([np.sum((theta[2 * m :] - 2 * theta[m : p - m] + theta[: p - 2 * m]) ** 2) for m in ms])


def _records(n: int, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    white = rng.normal(0.0, 0.05, n)
    return {
        "white": white,
        "large mean": white + 250.0,
        "rate random walk": white + np.cumsum(rng.normal(0.0, 3e-3, n)),
        "ramp and flicker-like": white + np.linspace(0, 5, n) + np.cumsum(rng.normal(0, 1e-3, n)) * 0.1,
        "quantized": np.round(white * 14.375) / 14.375,
    }


@pytest.mark.parametrize("seed", [1, 2])
def test_every_m_by_fft_equals_direct_sums_to_1e_10(seed: int) -> None:
    n = 6_000 + 37 * seed  # odd and even lengths, blocks of the divide and conquer cut in every way
    for name, rate in _records(n, seed).items():
        theta = conditioned_phase(rate, TS)
        top = n // 4
        fast = every_second_difference_sum(theta, top)
        ms = np.arange(1, top + 1)
        exact = _direct(theta, ms)
        rel = np.max(np.abs(fast / exact - 1))
        assert rel < 1e-10, (name, rel)
        np.testing.assert_allclose(second_difference_sums(theta, ms), exact, rtol=1e-12, err_msg=name)


def test_every_tau_agrees_with_allantools_oadev() -> None:
    rate = _records(4_000, 3)["rate random walk"]
    ms, avar = overlapping_avar_every(rate, TS)
    assert ms[0] == 1 and ms[-1] == 1_000
    taus, adev, _err, _n = allantools.oadev(rate, rate=1 / TS, data_type="freq", taus=ms * TS)
    assert taus.size == ms.size
    assert np.max(np.abs(np.sqrt(avar) / adev - 1)) < 1e-9


def test_the_compiled_pass_equals_the_every_m_result_and_refuses_taus_too_long() -> None:
    rate = _records(3_000, 4)["large mean"]
    _ms, every = overlapping_avar_every(rate, TS)
    pick = np.array([1, 2, 3, 10, 99, 500, 750])
    np.testing.assert_allclose(overlapping_avar(rate, TS, pick), every[pick - 1], rtol=1e-10)
    with pytest.raises(ValueError, match="phase points"):
        overlapping_avar(rate, TS, [1501])
    with pytest.raises(ValueError, match="phase points"):
        every_second_difference_sum(conditioned_phase(rate, TS), 1501)


def test_every_m_of_an_hour_equals_direct_sums_to_1e_10() -> None:
    """At an hour's length the expansion's terms are 10^4 and more times S(m) at small m: plain prefix sums of
    theta^2 alone were off by 60 eps of their total there. Drift, oscillation and random walk make it worse."""
    n = 360_000
    rng = np.random.default_rng(7)
    white = rng.normal(0.0, 0.05, n)
    hour = np.arange(n) / n
    records = {
        "white and rate random walk": white + np.cumsum(rng.normal(0.0, 2e-5, n)),
        "strong rate random walk": np.cumsum(rng.normal(0.0, 1e-3, n)),
        "warm-up drift": white + 3.0 * hour**2,
        "a slow oscillation": white + 0.3 * np.sin(2 * np.pi * 120 * hour),
        "quantized": np.round(white * 14.375 + np.cumsum(rng.normal(0.0, 3e-3, n))) / 14.375,
    }
    top = n // 4
    ms = np.unique(np.concatenate([np.arange(1, 40), np.geomspace(40, top, 30).astype(np.int64)]))
    for name, rate in records.items():
        theta = conditioned_phase(rate, TS)
        fast = every_second_difference_sum(theta, top)[ms - 1]
        rel = np.max(np.abs(fast / _direct(theta, ms) - 1))
        assert rel < 1e-10, (name, rel)


def test_every_m_of_short_records_up_to_the_longest_m_each_allows() -> None:
    """Every length from 3 phase points and every top m up to the longest a length allows (2 m < P): a segment
    of a record with gaps asks for exactly that (allan_curves(..., "every", segments=...))."""
    rng = np.random.default_rng(12)
    for p in range(3, 70):
        theta = rng.normal(size=p) + np.linspace(0, 3, p) ** 2
        for top in range(1, (p + 1) // 2):
            fast = every_second_difference_sum(theta, top)
            np.testing.assert_allclose(fast, _direct(theta, np.arange(1, top + 1)), rtol=1e-9, err_msg=f"{p} {top}")
