"""The compiled kernels the tuner runs on: lfilter's outputs to the last bit, and window sums by definition."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import lfilter

from hilstation.filters.recursive import lfilter_rows, lfilter_rows_sums
from hilstation.filters.window_sums import window_sums
from hilstation.tune.fusion import Fusion


@st.composite
def stable_filters(draw: st.DrawFn) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A first- or second-order filter with poles inside the unit circle (as the fusion stage's), any zeros."""
    order = draw(st.sampled_from((1, 2)))
    coef = st.floats(-2.0, 2.0, allow_nan=False, allow_subnormal=False)
    num = tuple(draw(coef) for _ in range(draw(st.integers(1, order + 1))))
    poles = [draw(st.floats(-0.999, 0.999)) for _ in range(order)]
    den = tuple(float(v) for v in np.poly(poles)) if order == 2 else (1.0, -poles[0])
    scale = draw(st.sampled_from((1.0, 2.5)))  # a leading coefficient other than 1 is normalised, as lfilter does
    return num, tuple(scale * v for v in den)


@settings(max_examples=150, deadline=None)
@given(stable_filters(), st.integers(1, 9), st.integers(1, 300), st.integers(0, 2**32 - 1))
def test_lfilter_rows_is_lfilter_bit_for_bit(
    filt: tuple[tuple[float, ...], tuple[float, ...]], rows: int, samples: int, seed: int
) -> None:
    num, den = filt
    rng = np.random.default_rng(seed)
    x = rng.standard_normal((rows, samples)) * 10.0
    zi = rng.standard_normal((rows, len(den) - 1))
    want, want_zf = lfilter(num, den, x, axis=1, zi=zi)
    got, got_zf = lfilter_rows(num, den, x, zi)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(got_zf, want_zf)
    y, zf, total, square = lfilter_rows_sums(num, den, x, zi)
    np.testing.assert_array_equal(y, want)
    np.testing.assert_array_equal(zf, want_zf)
    np.testing.assert_allclose(total, want.sum(axis=1), rtol=1e-12, atol=1e-9 * np.abs(want).sum(axis=1).max())
    np.testing.assert_allclose(square, (want * want).sum(axis=1), rtol=1e-12)


def test_lfilter_rows_continues_across_blocks_as_one_call() -> None:
    """The tuner streams blocks and carries the state: the blocks' outputs join into the whole record's."""
    path = Fusion(0.98, 0.5).paths(0.01)
    rng = np.random.default_rng(3)
    x = rng.standard_normal((5, 10_001))
    whole, _ = lfilter_rows(path.num_accel, path.den, x, np.zeros((5, 2)))
    zi = np.zeros((5, 2))
    parts = []
    for start in range(0, x.shape[1], 1_000):
        y, zi = lfilter_rows(path.num_accel, path.den, x[:, start : start + 1_000], zi)
        parts.append(y)
    np.testing.assert_array_equal(np.concatenate(parts, axis=1), whole)


def test_other_orders_and_non_contiguous_input_are_lfilter_too() -> None:
    rng = np.random.default_rng(4)
    x = rng.standard_normal((4, 600))[:, ::2]  # a strided view
    num, den = (0.2, 0.1, 0.05, 0.01), (1.0, -0.5, 0.2, -0.05)  # third order: lfilter itself
    for n, d in ((num, den), ((0.3,), (1.0, -0.9))):
        zi = rng.standard_normal((4, len(d) - 1))
        want, want_zf = lfilter(n, d, x, axis=1, zi=zi)
        got, got_zf, total, _ = lfilter_rows_sums(n, d, x, zi)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(got_zf, want_zf)
        np.testing.assert_allclose(total, want.sum(axis=1), rtol=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    st.integers(1, 4),
    st.integers(1, 200),
    st.lists(st.tuples(st.integers(0, 3), st.integers(1, 9)), min_size=1, max_size=12),
    st.booleans(),
    st.integers(0, 2**32 - 1),
)
def test_window_sums_are_the_sums_of_the_last_samples(
    sources: int, samples: int, spec: list[tuple[int, int]], sums: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    history = 8
    ext = rng.standard_normal((sources, history + samples))
    source = np.array([s % sources for s, _ in spec])
    length = np.array([q for _, q in spec])
    out, total, square = window_sums(ext, history, source, length, sums=sums)
    want = np.array(
        [
            [ext[s, history + t - q + 1 : history + t + 1].sum() for t in range(samples)]
            for s, q in zip(source, length, strict=True)
        ]
    )
    np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12)
    if sums:
        np.testing.assert_allclose(total, want.sum(axis=1), rtol=1e-11, atol=1e-10)
        np.testing.assert_allclose(square, (want * want).sum(axis=1), rtol=1e-11)
    else:
        assert not total.any() and not square.any()


def test_window_sums_refuse_a_window_longer_than_its_history() -> None:
    with pytest.raises(ValueError, match=r"1 \.\. 3"):
        window_sums(np.zeros((1, 10)), 2, np.array([0]), np.array([4]), sums=True)
    with pytest.raises(ValueError, match=r"1 \.\. 3"):
        window_sums(np.zeros((1, 10)), 2, np.array([0]), np.array([0]), sums=True)
