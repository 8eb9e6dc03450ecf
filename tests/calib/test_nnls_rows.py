"""The stacked exact NNLS (calib/nnls_rows.py) against scipy.optimize.nnls, one problem at a time: power-law
bases as the Allan fit's, data that make the constraints bind or not, and the bootstrap's weighted refits."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import nnls

from hilstation.calib.allan import basis_of, weighted_nnls
from hilstation.calib.nnls_rows import nnls_rows, weighted_nnls_rows


def _problem(seed: int, rows: int, taus: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    tau = np.logspace(-2, 3, taus)
    basis = basis_of(tau)[:, :k]
    a = basis[None] * rng.uniform(0.5, 2.0, (rows, taus, 1)) / (basis @ np.ones(k))[None, :, None]
    truth = rng.uniform(-1.0, 1.0, (rows, k))  # some negative: those terms are held at 0
    b = np.einsum("rtk,rk->rt", a, truth) + rng.normal(0, 0.05, (rows, taus))
    return a, b


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rows=st.integers(1, 12), taus=st.integers(6, 40), k=st.integers(1, 4))
def test_each_row_is_scipys_nnls_solution(seed: int, rows: int, taus: int, k: int) -> None:
    a, b = _problem(seed, rows, taus, k)
    x = nnls_rows(a, b)
    assert x.shape == (rows, k) and np.all(x >= 0)
    for r in range(rows):
        want, _ = nnls(a[r], b[r])
        size = max(np.abs(want).max(), 1e-12)
        assert np.allclose(x[r], want, rtol=0, atol=1e-9 * size), (x[r], want)
        # no worse than scipy's (both optimal: the same residual to rounding)
        assert np.linalg.norm(a[r] @ x[r] - b[r]) <= np.linalg.norm(a[r] @ want - b[r]) * (1 + 1e-12) + 1e-15


def _scipy_weighted_nnls(basis: np.ndarray, avar: np.ndarray, edf: np.ndarray) -> np.ndarray:
    """calib.allan.weighted_nnls's iteration written out with scipy's active-set nnls."""
    model = avar.copy()
    for _ in range(5):
        w = np.sqrt(edf / 2) / np.maximum(model, 0.25 * avar)
        coef, _ = nnls(basis * w[:, None], avar * w)
        model = basis @ coef
    return coef


def _bootstrap_like(seed: int, taus: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    tau = np.logspace(-1, 2.5, taus)
    basis = basis_of(tau)[:, :4]
    true = np.array([1e-8, 1e-4, 4e-7, 1e-9])
    edf = np.maximum(3000 / tau, 2.0)
    avar = (basis @ true)[:, None] * rng.chisquare(edf[:, None], (tau.size, 200)) / edf[:, None]
    return basis, avar, edf


def test_the_bootstraps_weighted_refits_match_scipys_one_at_a_time() -> None:
    basis, avar, edf = _bootstrap_like(7, 24)
    stacked = weighted_nnls_rows(basis, avar, edf)
    one_by_one = np.array([_scipy_weighted_nnls(basis, avar[:, r], edf) for r in range(200)])
    assert np.array_equal(stacked == 0, one_by_one == 0)  # the same terms held at zero
    nonzero = one_by_one > 0
    assert np.allclose(stacked[nonzero], one_by_one[nonzero], rtol=1e-9, atol=0)
    assert nonzero.any(axis=0).all() and (~nonzero).any()  # every term fitted somewhere, some held at zero
    # the point fit (calib.allan.weighted_nnls: the exact solver on one row) is the stacked one's row to rounding
    point = np.array([weighted_nnls(basis, avar[:, r], edf) for r in range(200)])
    assert np.allclose(point, stacked, rtol=1e-10, atol=0) and np.array_equal(point == 0, stacked == 0)


@pytest.mark.parametrize("taus", [2, 3])
def test_a_fit_over_fewer_taus_than_terms_is_scipys(taus: int) -> None:
    # a basis short of rank has no unique least-squares solution on a support: weighted_nnls takes scipy's there
    basis, avar, edf = _bootstrap_like(11, taus)
    for r in range(20):
        got = weighted_nnls(basis, avar[:, r], edf)
        assert np.array_equal(got, _scipy_weighted_nnls(basis, avar[:, r], edf)), r


def test_more_terms_than_it_solves_is_an_error() -> None:
    with pytest.raises(ValueError, match="1 to 6 terms"):
        nnls_rows(np.ones((1, 10, 7)), np.ones((1, 10)))
