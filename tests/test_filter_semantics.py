"""The firmware filter chain's semantics on hand-computed cases."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hilstation.filters import CausalAverage, CausalMedian, ComplementaryFilter, FilterChain, FilterParams


def test_a_step_through_a_median_of_5_appears_2_samples_later() -> None:
    x = np.r_[np.zeros(10, int), np.full(10, 100)]
    y = CausalMedian(5).process(x)
    assert list(y[10:13]) == [0, 0, 100]  # (n - 1) // 2 = 2 samples late


def test_median_removes_a_spike_and_even_lengths_take_the_lower_middle() -> None:
    x = np.array([5, 5, 5, 900, 5, 5, 5])
    assert list(CausalMedian(3).process(x)) == [5] * 7
    assert list(CausalMedian(4).process(np.array([1, 2, 3, 4]))) == [1, 1, 1, 2]  # windows 1111,1112,1123,1234


def test_average_of_n_delays_a_ramp_by_half_the_window() -> None:
    ramp = np.arange(100)
    y = CausalAverage(9).process(ramp)
    assert np.allclose(y[20:], ramp[20:] - 4)  # (9 - 1) / 2 samples


def test_streaming_equals_one_pass() -> None:
    rng = np.random.default_rng(2)
    x = rng.integers(-50, 50, (500, 3))
    m, a = CausalMedian(7), CausalAverage(5)
    whole = CausalAverage(5).process(CausalMedian(7).process(x))
    parts = np.concatenate([a.process(m.process(x[i : i + 33])) for i in range(0, 500, 33)])
    assert np.array_equal(whole, parts)


def test_complementary_filter_time_constant() -> None:
    b, ts = 0.985, 0.01
    cf = ComplementaryFilter(b, ts)
    cf.process(np.zeros(1), np.zeros(1))
    y = cf.process(np.zeros(2000), np.ones(2000))  # the accelerometer angle steps to 1 deg, no rotation
    tau_s = b * ts / (1 - b)  # 0.657 s
    k = round(tau_s / ts)
    assert y[k - 1] == pytest.approx(1 - np.exp(-1), abs=0.01)
    assert y[-1] == pytest.approx(1.0, abs=1e-9)


def test_gyro_carries_fast_motion_accelerometer_removes_drift() -> None:
    p = FilterParams(b=0.98, gyro_median_len=1, gyro_avg_len=1, accel_median_len=1, accel_avg_len=1)
    chain = FilterChain(p)
    n = 3000
    gyro = np.zeros((n, 3), int)
    gyro[:, 1] = 14  # a constant +0.974 deg/s bias that is not real rotation
    accel = np.tile([0, 0, 256], (n, 1))
    pitch = chain.process(gyro, accel).pitch_deg
    steady = 14 / 14.375 * p.b * p.ts_s / (1 - p.b)  # tau * bias
    assert pitch[-1] == pytest.approx(steady, rel=1e-3)


def _bias_recursion(b: float, ts: float, ki: float, w: np.ndarray, a: np.ndarray) -> np.ndarray:  # type: ignore[type-arg]
    """fusion 1 sample by sample, as params.toml and the C firmware state it (float64 here)."""
    b, ts, ki = (float(np.float32(v)) for v in (b, ts, ki))
    alpha, beta, out = float(a[0]), 0.0, []
    for wk, ak in zip(w, a, strict=True):
        alpha = b * (alpha + (wk - beta) * ts) + (1 - b) * ak
        beta += ki * ts * (alpha - ak)
        out.append(alpha)
    return np.array(out)


@given(
    b=st.sampled_from([0.0, 0.5, 0.95, 0.985, 0.999]),
    ki=st.sampled_from([0.0, 0.01, 0.5, 10.0]),
    cuts=st.lists(st.integers(1, 399), max_size=6),
    seed=st.integers(0, 2**16),
)
@settings(max_examples=60, deadline=None)
def test_the_bias_integrators_blocks_equal_its_recursion(b: float, ki: float, cuts: list[int], seed: int) -> None:
    """fusion 1 over any split into blocks is the recursion sample by sample (b 0 and ki 0 included)."""
    rng = np.random.default_rng(seed)
    w, a = rng.normal(0.3, 2.0, 400), rng.normal(1.0, 3.0, 400)
    cf = ComplementaryFilter(b, 0.01, fusion=1, ki=ki)
    edges = [0, *sorted(set(cuts)), 400]
    out = np.concatenate([cf.process(w[i:j], a[i:j]) for i, j in itertools.pairwise(edges)])
    assert np.allclose(out, _bias_recursion(b, 0.01, ki, w, a), rtol=0, atol=2e-6 * max(1.0, np.abs(out).max()))


def test_the_bias_integrator_finds_a_bias_left_in_the_rate() -> None:
    """A board at rest with 0.974 deg/s of bias left in the rate: the paper's filter settles tau x bias off
    (0.48 deg at b 0.98), fusion 1 estimates the bias and its angle returns to the accelerometer's."""
    n = 60_000  # 10 min at 100 Hz; ki 0.5 1/s^2: a bias time constant of about 4 s
    gyro = np.zeros((n, 3), int)
    gyro[:, 1] = 14
    accel = np.tile([0, 0, 256], (n, 1))
    plain = FilterChain(FilterParams(b=0.98, gyro_median_len=1, gyro_avg_len=1)).process(gyro, accel)
    params = FilterParams(b=0.98, gyro_median_len=1, gyro_avg_len=1, fusion=1, cf_ki=0.5)
    chain = FilterChain(params)
    out = chain.process(gyro, accel)
    assert plain.pitch_deg[-1] == pytest.approx(14 / 14.375 * 0.98 * 0.01 / 0.02, rel=1e-3)
    assert abs(out.pitch_deg[-1]) < 1e-4
    assert chain._pitch.bias_dps == pytest.approx(14 / 14.375, rel=1e-5)


def test_a_new_fusion_stage_restarts_the_bias_estimate_and_a_new_ki_keeps_it() -> None:
    gyro = np.tile([0, 14, 0], (6000, 1))
    accel = np.tile([0, 0, 256], (6000, 1))
    base = FilterParams(b=0.98, gyro_median_len=1, gyro_avg_len=1, fusion=1, cf_ki=0.5)
    chain = FilterChain(base)
    chain.process(gyro, accel)
    kept = chain._pitch.bias_dps
    assert kept > 0.5
    chain.retune(dataclasses.replace(base, cf_ki=1.0))
    assert chain._pitch.bias_dps == kept
    chain.retune(dataclasses.replace(base, fusion=0))
    assert chain._pitch.bias_dps == 0.0
