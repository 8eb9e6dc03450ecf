"""hilstation/calib/allan_sums.py of commit d5656d3 (every m's expansion on plain prefix sums, the direct pass
unrolled by hand, the end corrections' divide and conquer one transform a span), kept to benchmark the present
one against in the same run. Not used by hilstation.

For phase theta (P points) and cluster size m, the overlapping Allan variance needs

    S(m) = sum_{k=0}^{K-1} (theta[k+2m] - 2 theta[k+m] + theta[k])^2,   K = P - 2m.

**A few m (the log-spaced taus of a calibration):** `second_difference_sums`, one compiled pass over the record
per m with four partial sums (numpy needs three passes and a dot product per m: 4x the memory traffic).

**Every m = 1 .. M:** expanding the square,

    S(m) = A2 + 4 B2 + C2 - 4 (C(m) - H(m)) - 4 (C(m) - T(m)) + 2 C(2m)

with A2, B2, C2 windowed sums of theta^2 (one prefix sum), C(l) the full autocorrelation of theta at lag l (one
FFT), and the two end corrections H(m) = sum_{j<m} theta[j] theta[j+m] (the lag-m autocorrelation of the first
2m points) and T(m) (the same of the last 2m). H and T for every m come from a divide and conquer over m: on
[lo, hi) the part of the sum with j < mid is one cross-correlation (FFT) for all m in [mid, hi); the rest recurses;
blocks of BASE m are summed directly (compiled). O(P log^2 P) in all, against O(P M) for direct sums.

The expansion cancels: each term is about P theta^2, S(m) about P (sigma tau)^2, so the FFT's rounding (about
1e-16 of the largest term) is a larger part of S at small m. The record is first made as small as the sums
allow (the rate's mean removed, which only tilts theta, and theta centred: second differences do not see
either), and every m whose S the rounding could move by more than REL_ROUNDING of itself is summed directly: on a gyro's
record the first few m, on a record dominated by rate random walk the first thousands (slower, never less exact).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import cast

import numpy as np
import numpy.typing as npt
from scipy import fft as sp_fft

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
BASE = 512  # cluster sizes summed directly at the bottom of the divide and conquer
REL_ROUNDING = 1e-10  # the largest share of S(m) the FFT's rounding may be, else m is summed directly
# the expansion's rounding error, per unit of sum(theta^2): measured at 50-100 eps on white and random-walk rates
# (tests/calib/test_allan_sums.py), taken with a margin
_ROUNDING_PER_TERM = 256 * float(np.finfo(np.float64).eps)


def _sums(theta: F64, ms: I64, out: F64) -> None:  # pragma: no cover (compiled by numba)
    p = theta.shape[0]
    for i in range(ms.shape[0]):
        m = ms[i]
        k_end = p - 2 * m
        s0 = s1 = s2 = s3 = 0.0
        k = 0
        while k + 4 <= k_end:
            d0 = theta[k + 2 * m] - 2.0 * theta[k + m] + theta[k]
            d1 = theta[k + 1 + 2 * m] - 2.0 * theta[k + 1 + m] + theta[k + 1]
            d2 = theta[k + 2 + 2 * m] - 2.0 * theta[k + 2 + m] + theta[k + 2]
            d3 = theta[k + 3 + 2 * m] - 2.0 * theta[k + 3 + m] + theta[k + 3]
            s0 += d0 * d0
            s1 += d1 * d1
            s2 += d2 * d2
            s3 += d3 * d3
            k += 4
        while k < k_end:
            d0 = theta[k + 2 * m] - 2.0 * theta[k + m] + theta[k]
            s0 += d0 * d0
            k += 1
        out[i] = (s0 + s1) + (s2 + s3)


def _sums_rows(theta: F64, ms: I64, out: F64) -> None:  # pragma: no cover (compiled by numba)
    """_sums for every row of theta (R, P): out (len(ms), R)."""
    p = theta.shape[1]
    for r in range(theta.shape[0]):
        row = theta[r]
        for i in range(ms.shape[0]):
            m = ms[i]
            s0 = s1 = 0.0
            k = 0
            k_end = p - 2 * m
            while k + 2 <= k_end:
                d0 = row[k + 2 * m] - 2.0 * row[k + m] + row[k]
                d1 = row[k + 1 + 2 * m] - 2.0 * row[k + 1 + m] + row[k + 1]
                s0 += d0 * d0
                s1 += d1 * d1
                k += 2
            if k < k_end:
                d0 = row[k + 2 * m] - 2.0 * row[k + m] + row[k]
                s0 += d0 * d0
            out[i, r] = s0 + s1


def _triangle(theta: F64, lo: int, hi: int, head: F64) -> None:  # pragma: no cover (compiled by numba)
    """head[m] += sum_{lo <= j < m} theta[j] theta[j + m] for m in [lo, hi)."""
    for m in range(lo + 1, hi):
        s0 = s1 = 0.0
        j = lo
        while j + 2 <= m:
            s0 += theta[j] * theta[j + m]
            s1 += theta[j + 1] * theta[j + 1 + m]
            j += 2
        if j < m:
            s0 += theta[j] * theta[j + m]
        head[m] += s0 + s1


@functools.cache
def _rows_kernel() -> Callable[[F64, I64, F64], None]:
    import numba  # noqa: PLC0415 (see _kernels)

    return cast(Callable[[F64, I64, F64], None], numba.njit(cache=True, nogil=True, fastmath=True)(_sums_rows))


def second_difference_sums_rows(theta: npt.ArrayLike, ms: npt.ArrayLike) -> F64:
    """S(m) of each row of theta (R, P), each m of ms: shape (len(ms), R). One compiled call for all rows (the
    bootstrap's 200 replicas of 4,096 bins would spend more on 200 calls than on the sums)."""
    th = np.ascontiguousarray(theta, dtype=np.float64)
    m = np.ascontiguousarray(ms, dtype=np.int64)
    out = np.empty((m.size, th.shape[0]))
    _rows_kernel()(th, m, out)
    return out


def conditioned_phases(rate: npt.ArrayLike, ts_s: float) -> F64:
    """conditioned_phase of every column of rate (N, R), as rows: (R, N + 1)."""
    y = np.asarray(rate, dtype=np.float64)
    theta = np.zeros((y.shape[1], y.shape[0] + 1))
    np.cumsum((y - y.mean(axis=0)).T, axis=1, out=theta[:, 1:])
    theta *= ts_s
    theta -= theta.mean(axis=1, keepdims=True)
    return theta


@functools.cache
def _kernels() -> tuple[Callable[[F64, I64, F64], None], Callable[[F64, int, int, F64], None]]:
    import numba  # noqa: PLC0415 (on first use: 0.15 s to import, and only the Allan computations need it)

    # fastmath lets the compiler reorder the sums into SIMD lanes (about 2x); each sum's rounding stays at a few
    # units of the last place of itself, far below the 1e-9 the Allan deviation is held to
    jit = numba.njit(cache=True, nogil=True, fastmath=True)
    return cast(Callable[[F64, I64, F64], None], jit(_sums)), cast(Callable[[F64, int, int, F64], None], jit(_triangle))


def second_difference_sums(theta: npt.ArrayLike, ms: npt.ArrayLike) -> F64:
    """S(m) for each m of ms (each >= 1 with 2m < P) of one phase record theta (P,)."""
    th = np.ascontiguousarray(theta, dtype=np.float64)
    m = np.ascontiguousarray(ms, dtype=np.int64)
    out = np.empty(m.size)
    _kernels()[0](th, m, out)
    return out


def _correlation(x: F64, y: F64, lags: int) -> F64:
    """c[d] = sum_i x[i] y[i + d] for d = 0 .. lags - 1 (y zero beyond its end)."""
    size = sp_fft.next_fast_len(x.size + y.size, real=True)
    c = sp_fft.irfft(np.conj(sp_fft.rfft(x, size)) * sp_fft.rfft(y, size), size)
    return np.asarray(c[:lags], dtype=np.float64)


def _head_sums(theta: F64, top: int) -> F64:
    """H[m] = sum_{j<m} theta[j] theta[j+m] for m = 0 .. top - 1 (H[0] = 0); needs 2 (top - 1) < theta.size."""
    head = np.zeros(top)
    triangle = _kernels()[1]
    stack = [(0, top)]
    while stack:
        lo, hi = stack.pop()
        if hi - lo <= BASE:
            triangle(theta, lo, hi, head)
            continue
        mid = (lo + hi) // 2
        # for m in [mid, hi): the products with j in [lo, mid): x = theta[lo:mid] against theta from lo + mid on
        y = theta[lo + mid : min(theta.size, lo + hi + (mid - lo))]
        head[mid:hi] += _correlation(theta[lo:mid], y, hi - mid)
        stack += [(lo, mid), (mid, hi)]
    return head


def conditioned_phase(rate: npt.ArrayLike, ts_s: float) -> F64:
    """The phase of rate (N,) as the sums want it: theta[k] = ts * sum(rate[:k] - mean), centred (N + 1,)."""
    return np.asarray(conditioned_phases(np.asarray(rate, dtype=np.float64)[:, None], ts_s)[0], dtype=np.float64)


def every_second_difference_sum(theta: npt.ArrayLike, top_m: int) -> F64:
    """S(m) for every m = 1 .. top_m of one phase record theta (P,), 2 top_m < P: shape (top_m,)."""
    th = np.ascontiguousarray(theta, dtype=np.float64)
    p = th.size
    if not 1 <= top_m < (p + 1) // 2:
        raise ValueError(f"m up to {top_m} needs more than {2 * top_m} phase points, have {p}")
    m = np.arange(1, top_m + 1, dtype=np.int64)
    k = p - 2 * m
    sq = np.zeros(p + 1)
    np.cumsum(th * th, out=sq[1:])
    a2 = sq[p] - sq[2 * m]
    b2 = sq[p - m] - sq[m]
    c2 = sq[k]
    auto = _correlation(th, th, 2 * top_m + 1)
    head = _head_sums(th, top_m + 1)[1:]
    tail = _head_sums(np.ascontiguousarray(th[::-1]), top_m + 1)[1:]
    s = a2 + 4 * b2 + c2 - 4 * (auto[m] - head) - 4 * (auto[m] - tail) + 2 * auto[2 * m]
    # where rounding could matter, sum directly: the FFT's error bound against the value it gives
    bound = _ROUNDING_PER_TERM * sq[p]
    direct = np.flatnonzero(np.abs(s) * REL_ROUNDING < bound)
    if direct.size:
        s[direct] = second_difference_sums(th, m[direct])
    return np.asarray(s, dtype=np.float64)
