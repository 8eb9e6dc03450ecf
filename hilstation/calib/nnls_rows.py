"""Non-negative least squares of many small problems at once (pure): the bootstrap's 200 refits of four terms.

min ||A_r x - b_r|| subject to x >= 0, for every r, exactly: the solution is the unconstrained least-squares
solution on its own support, and every support's solution that is positive is a feasible point, so the solution
is the feasible one of least residual among the 2^k supports (16 for the four fitted terms). All of them for every
r are one stacked solve (normal equations of unit-scaled columns), half the time of one scipy.optimize.nnls call
per problem, whose checks and wrapping cost more than its 4-column solve. On the bootstrap's problems the two
agree to 3e-11 of each coefficient (tests/calib/test_nnls_rows.py)."""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
MAX_TERMS = 6  # 63 supports: past this an active-set method is the better tool


@functools.cache
def _supports(k: int) -> npt.NDArray[np.bool_]:
    """Every support of k terms, the empty one first: (2^k, k), True where a term is in (read-only)."""
    out = np.array(list(itertools.product([False, True], repeat=k)), dtype=bool)
    out.flags.writeable = False
    return out


def nnls_rows(a: F64, b: F64) -> F64:
    """x >= 0 minimising ||a[r] @ x[r] - b[r]|| for each r: a (R, T, k), b (R, T), T >= k; returns x (R, k).
    Each a[r] must have full column rank (a basis of distinct power laws, weighted, does)."""
    rows, _, k = a.shape
    if not 0 < k <= MAX_TERMS:
        raise ValueError(f"nnls_rows solves 1 to {MAX_TERMS} terms, not {k}")
    # normal equations of the columns scaled to unit length (the terms' columns span many decades: unscaled, the
    # Gram matrix of a 4-term Allan basis is too ill-conditioned to solve to the last digits)
    scale = 1.0 / np.sqrt(np.einsum("rtk,rtk->rk", a, a))
    scaled = a * scale[:, None, :]
    gram = np.matmul(scaled.transpose(0, 2, 1), scaled)  # (R, k, k)
    rhs = np.matmul(scaled.transpose(0, 2, 1), b[:, :, None])[:, :, 0]  # (R, k)
    # every support's system in one solve: the terms outside a support get the identity row and column and a zero
    # right-hand side, so their x is 0 and the others' is the least-squares solution on the support
    inside = _supports(k)  # (S, k)
    both = inside[:, :, None] & inside[:, None, :]
    systems = np.where(both[None], gram[:, None], np.eye(k)[None, None])  # (R, S, k, k)
    x = np.linalg.solve(systems, np.where(inside[None], rhs[:, None], 0.0)[..., None])[..., 0]  # (R, S, k)
    # |b - a x|^2 = b.b - 2 x.rhs + x.gram.x: its rounding (of b.b) can only choose between supports whose
    # residuals agree to it, whose solutions then agree too (the problem is strictly convex)
    residual = (
        np.einsum("rt,rt->r", b, b)[:, None]
        - 2 * np.einsum("rsk,rk->rs", x, rhs)
        + np.einsum("rsj,rjk,rsk->rs", x, gram, x)
    )
    feasible = np.all((x > 0) | ~inside[None], axis=2)  # the empty support always is
    best = np.argmin(np.where(feasible, residual, np.inf), axis=1)
    return np.asarray(x[np.arange(rows), best] * scale, dtype=np.float64)


def weighted_nnls_rows(
    basis: F64, avar: F64, edf: F64, iterations: int = 5, solve: Callable[[F64, F64], F64] = nnls_rows
) -> F64:
    """calib.allan.weighted_nnls for every column of avar (T, R) at once: (R, k) coefficients. The weights,
    sqrt(edf / 2) / max(model, avar / 4), iterated from the data; solve is nnls_rows or a solver of its shapes."""
    data = np.ascontiguousarray(avar.T)  # (R, T)
    model = data.copy()
    coef = np.zeros((data.shape[0], basis.shape[1]))
    for _ in range(iterations):
        w = np.sqrt(edf / 2) / np.maximum(model, 0.25 * data)  # (R, T)
        coef = solve(basis[None, :, :] * w[:, :, None], data * w)
        model = coef @ basis.T
    return coef
