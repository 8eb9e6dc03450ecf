"""The Allan variance's inner sums, fast (pure): squared second differences of a phase record, for a few
cluster sizes directly (compiled), for every cluster size by FFT.

For phase theta (P points) and cluster size m, the overlapping Allan variance needs

    S(m) = sum_{k=0}^{K-1} (theta[k+2m] - 2 theta[k+m] + theta[k])^2,   K = P - 2m.

**A few m (the log-spaced taus of a calibration):** `second_difference_sums`, one compiled pass over the record
per m, written so that the compiler vectorises it (numpy needs three passes and a dot product per m).

**Every m = 1 .. M:** expanding the square,

    S(m) = A2 + 4 B2 + C2 - 4 (C(m) - H(m)) - 4 (C(m) - T(m)) + 2 C(2m)

with A2, B2, C2 windowed sums of theta^2 (one prefix sum), C(l) the full autocorrelation of theta at lag l (one
FFT), and the two end corrections H(m) = sum_{j<m} theta[j] theta[j+m] (the lag-m autocorrelation of the first
2m points) and T(m) (the same of the last 2m). H and T for every m come from a divide and conquer over m: on
[lo, hi) the part of the sum with j < mid is one cross-correlation (FFT) for all m in [mid, hi); the rest recurses;
spans of at most BASE m are summed directly (compiled). O(P log^2 P) in all, against O(P M) for direct sums.

The expansion cancels: each term is about P theta^2, S(m) about P (sigma tau)^2, so rounding of the order of
1e-16 of the largest term is a larger part of S at small m. Three things keep it small:

- the record is made as small as the sums allow: its least-squares quadratic is taken out (second differences
  do not see the linear part, and see the quadratic a k^2 as the same 2 a m^2 at every k, added back exactly), so
  a drifting rate costs nothing;
- the prefix sums and each m's combination of terms are compensated sums (on an hour, numpy's plain cumsum of
  theta^2 alone was 60 eps of the total; the FFT's correlations are a few eps);
- every m whose S the remaining rounding could move by more than REL_ROUNDING of itself is summed directly: on a
  gyro's stationary record none or the first few m, on one dominated by rate random walk or a slow oscillation
  the first thousand or more (slower, never less exact).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import NamedTuple, cast

import numpy as np
import numpy.typing as npt
from scipy import fft as sp_fft

from hilstation.jit import load_numba

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
BASE = 64  # at most this many cluster sizes are summed directly at the bottom of the divide and conquer
REL_ROUNDING = 1e-10  # the largest share of S(m) the FFT's rounding may be, else m is summed directly
_EPS = float(np.finfo(np.float64).eps)
# the FFT correlations' rounding in S(m), per unit of sum(phi^2): measured at 10-27 eps on an hour of white, random
# walk, drifting and quantised rates (tests/calib/test_allan_sums.py), taken with a margin
_FFT_ROUNDING = 64 * _EPS


def _sums(theta: F64, ms: I64, steps: F64, out: F64) -> None:  # pragma: no cover (compiled by numba)
    """out[i] = sum_k (D(ms[i])[k] + steps[i])^2: S(m) of theta plus a quadratic whose second difference at m is
    steps[i]. Written as three aligned slices and one accumulator so that the compiler vectorises the loop (with
    more accumulators or indexed loads it stays scalar, about 5x slower)."""
    p = theta.shape[0]
    for i in range(ms.shape[0]):
        m = ms[i]
        step = steps[i]
        late = theta[2 * m :]
        mid = theta[m:]
        acc = 0.0
        for k in range(p - 2 * m):
            d = late[k] - 2.0 * mid[k] + theta[k] + step
            acc += d * d
        out[i] = acc


def _sums_rows(theta: F64, ms: I64, out: F64) -> None:  # pragma: no cover (compiled by numba)
    """_sums for every row of theta (R, P): out (len(ms), R)."""
    p = theta.shape[1]
    for r in range(theta.shape[0]):
        row = theta[r]
        for i in range(ms.shape[0]):
            m = ms[i]
            late = row[2 * m :]
            mid = row[m:]
            acc = 0.0
            for k in range(p - 2 * m):
                d = late[k] - 2.0 * mid[k] + row[k]
                acc += d * d
            out[i, r] = acc


def _triangles(ends: F64, base: int, top: int, sums: F64) -> None:  # pragma: no cover (compiled by numba)
    """sums[r, m] += sum_{lo <= j < m} ends[r, j] ends[r, j + m] for every m < top, lo = m // base * base: the
    products within each span of base cluster sizes, for each row."""
    for r in range(ends.shape[0]):
        row = ends[r]
        for m in range(1, top):
            lo = m // base * base
            shifted = row[m:]
            acc = 0.0
            for j in range(lo, m):
                acc += row[j] * shifted[j]
            sums[r, m] += acc


def _prefix_sums(x: F64, hi: F64, lo: F64) -> None:  # pragma: no cover (compiled by numba, without fastmath)
    """hi[j] + lo[j] = sum(x[:j]) to about one rounding of the sum itself (Neumaier's compensated sum; numpy's
    cumsum adds one rounding a term, which on an hour of theta^2 came to 60 eps of the total)."""
    acc = 0.0
    comp = 0.0
    hi[0] = lo[0] = 0.0
    for i in range(x.shape[0]):
        v = x[i]
        t = acc + v
        if abs(acc) >= abs(v):
            comp += (acc - t) + v
        else:
            comp += (v - t) + acc
        acc = t
        hi[i + 1] = acc
        lo[i + 1] = comp


def _combine(  # noqa: PLR0917 (the expansion's parts, as the compiled kernel takes them)
    squares: F64, phases: F64, auto: F64, head: F64, tail: F64, curve: float, out: F64, size: F64
) -> None:  # pragma: no cover (compiled by numba, without fastmath)
    """out[m - 1] = S(m) for m = 1 .. out.size, from the expansion's parts, added with one rounding at the end;
    size[m - 1] = the sum of the terms' magnitudes (what their own roundings scale with).

    squares (2, P + 1): the prefix sums of phi^2 as hi and lo parts; phases the same of phi; auto, head, tail
    as in every_second_difference_sum; curve = 2 a, the second difference of the removed quadratic a k^2 at m = 1
    (it is 2 a m^2 at m, the same at every k): S(m) of phi + a k^2 = S_phi(m) + 2 (2 a m^2) sum_k D_phi(m)[k]
    + K (2 a m^2)^2."""
    p = squares.shape[1] - 1
    sq_hi = squares[0]
    sq_lo = squares[1]
    ph_hi = phases[0]
    ph_lo = phases[1]
    terms = np.empty(25)
    for i in range(out.shape[0]):
        m = i + 1
        k = p - 2 * m
        step = curve * m * m  # the quadratic's second difference at this m
        # windowed sums of phi^2 (with weights 1, 4, 1), of phi (weights 1, -2, 1: sum_k D_phi[k]), products
        terms[0] = sq_hi[p]
        terms[1] = -sq_hi[2 * m]
        terms[2] = 4.0 * sq_hi[p - m]
        terms[3] = -4.0 * sq_hi[m]
        terms[4] = sq_hi[k]
        terms[5] = sq_lo[p]
        terms[6] = -sq_lo[2 * m]
        terms[7] = 4.0 * sq_lo[p - m]
        terms[8] = -4.0 * sq_lo[m]
        terms[9] = sq_lo[k]
        terms[10] = -8.0 * auto[m]
        terms[11] = 4.0 * head[i]
        terms[12] = 4.0 * tail[i]
        terms[13] = 2.0 * auto[2 * m]
        w = 2.0 * step
        terms[14] = w * ph_hi[p]
        terms[15] = -w * ph_hi[2 * m]
        terms[16] = -2.0 * w * ph_hi[p - m]
        terms[17] = 2.0 * w * ph_hi[m]
        terms[18] = w * ph_hi[k]
        terms[19] = w * ph_lo[p]
        terms[20] = -w * ph_lo[2 * m]
        terms[21] = -2.0 * w * ph_lo[p - m]
        terms[22] = 2.0 * w * ph_lo[m]
        terms[23] = w * ph_lo[k]
        terms[24] = k * step * step
        acc = 0.0
        comp = 0.0
        total = 0.0
        for j in range(terms.shape[0]):  # Neumaier's compensated sum, as in _prefix_sums
            v = terms[j]
            t = acc + v
            if abs(acc) >= abs(v):
                comp += (acc - t) + v
            else:
                comp += (v - t) + acc
            acc = t
            total += abs(v)
        out[i] = acc + comp
        size[i] = total


@functools.cache
def _rows_kernel() -> Callable[[F64, I64, F64], None]:
    numba = load_numba()  # see _kernels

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


class _Kernels(NamedTuple):
    sums: Callable[[F64, I64, F64, F64], None]
    triangles: Callable[[F64, int, int, F64], None]
    prefix_sums: Callable[[F64, F64, F64], None]
    combine: Callable[[F64, F64, F64, F64, F64, float, F64, F64], None]


@functools.cache
def _kernels() -> _Kernels:
    numba = load_numba()  # on first use: 0.15 s to import, and only the Allan computations need it

    # fastmath lets the compiler reorder the sums into SIMD lanes; each sum's rounding stays at a few units of the
    # last place of itself, far below the 1e-9 the Allan deviation is held to. The compensated sums must not be
    # reordered (that would cancel their compensation), so they are compiled without it.
    fast = numba.njit(cache=True, nogil=True, fastmath=True)
    exact = numba.njit(cache=True, nogil=True)
    return _Kernels(
        cast(Callable[[F64, I64, F64, F64], None], fast(_sums)),
        cast(Callable[[F64, int, int, F64], None], fast(_triangles)),
        cast(Callable[[F64, F64, F64], None], exact(_prefix_sums)),
        cast(Callable[[F64, F64, F64, F64, F64, float, F64, F64], None], exact(_combine)),
    )


def second_difference_sums(theta: npt.ArrayLike, ms: npt.ArrayLike) -> F64:
    """S(m) for each m of ms (each >= 1 with 2m < P) of one phase record theta (P,)."""
    th = np.ascontiguousarray(theta, dtype=np.float64)
    m = np.ascontiguousarray(ms, dtype=np.int64)
    out = np.empty(m.size)
    _kernels().sums(th, m, np.zeros(m.size), out)
    return out


def _correlation(x: F64, y: F64, lags: int) -> F64:
    """c[..., d] = sum_i x[..., i] y[..., i + d] for d = 0 .. lags - 1, row by row (y zero beyond its end). The
    transform is only as long as those lags need: the circular products wrap past index x.size + lags - 2."""
    size = sp_fft.next_fast_len(x.shape[-1] + lags - 1, real=True)
    c = sp_fft.irfft(np.conj(sp_fft.rfft(x, size)) * sp_fft.rfft(y, size), size)
    return np.asarray(c[..., :lags], dtype=np.float64)


def _autocorrelation(x: F64, lags: int) -> F64:
    """c[d] = sum_i x[i] x[i + d] for d = 0 .. lags - 1: one forward transform (its power) and one back."""
    size = sp_fft.next_fast_len(x.size + lags - 1, real=True)
    spectrum = sp_fft.rfft(x, size)
    c = sp_fft.irfft(spectrum.real**2 + spectrum.imag**2, size)
    return np.asarray(c[:lags], dtype=np.float64)


def _end_sums(theta: F64, top: int) -> F64:
    """The lag-m products of each end's first 2m points, for m = 0 .. top - 1: row 0 the head
    H[m] = sum_{j<m} theta[j] theta[j+m], row 1 the same of the reversed record (the tail); (2, top), [:, 0] = 0.
    Needs 2 (top - 1) < theta.size.

    A divide and conquer over m: on a span [lo, hi) of m, the products with j in [lo, mid) for every m in
    [mid, hi) are one cross-correlation, and the two halves recurse; spans of `base` m are summed directly. The m
    are padded up to base * 2^levels (the ends with zeros, which no m < top reaches), so the spans of a level
    are equal and evenly spaced: each level is one batched transform of strided views, both ends together."""
    levels = max(0, math.ceil(math.log2(top / BASE)))
    base = -(-top // 2**levels)
    span_top = base * 2**levels
    ends = np.zeros((2, 2 * span_top))
    used = min(2 * top, theta.size)  # m < top reaches index 2m - 1 at most
    ends[0, :used] = theta[:used]
    ends[1, :used] = theta[::-1][:used]
    sums = np.zeros((2, span_top))
    row, col = ends.strides
    for level in range(levels):
        size = span_top >> level  # each span's m; the first `count` spans reach below top
        half = size // 2
        count = -(-top // size)
        # x[i] = ends[lo + i], y[i + d] = ends[lo + half + lo + i + d] for d = m - (lo + half), lo = node * size
        x = np.lib.stride_tricks.as_strided(ends, (2, count, half), (row, size * col, col), writeable=False)
        y = np.lib.stride_tricks.as_strided(
            ends[:, half:], (2, count, half + half - 1), (row, 2 * size * col, col), writeable=False
        )
        sums.reshape(2, -1, size)[:, :count, half:] += _correlation(x, y, half)
    _kernels().triangles(ends, base, top, sums)
    return sums[:, :top]


def conditioned_phase(rate: npt.ArrayLike, ts_s: float) -> F64:
    """The phase of rate (N,) as the sums want it: theta[k] = ts * sum(rate[:k] - mean), centred (N + 1,)."""
    return np.asarray(conditioned_phases(np.asarray(rate, dtype=np.float64)[:, None], ts_s)[0], dtype=np.float64)


def _without_quadratic(theta: F64) -> tuple[F64, float]:
    """theta less its least-squares quadratic c0 + c1 u + c2 (u^2 - mean u^2), u = k / h - 1 on [-1, 1], and 2 a,
    the second difference at m = 1 of what was removed (a k^2 with a = c2 / h^2; the linear part has none)."""
    p = theta.size
    h = (p - 1) / 2
    u = np.arange(p, dtype=np.float64) / h - 1.0
    q2 = u * u
    q2 -= q2.mean()
    # 1, u and q2 are orthogonal on the symmetric grid: each coefficient is one dot product
    c0 = theta.mean()
    c1 = float(np.dot(theta, u) / np.dot(u, u))
    c2 = float(np.dot(theta, q2) / np.dot(q2, q2))
    phi = theta - c0
    phi -= c1 * u
    phi -= c2 * q2
    return phi, 2.0 * c2 / (h * h)


def every_second_difference_sum(theta: npt.ArrayLike, top_m: int) -> F64:
    """S(m) for every m = 1 .. top_m of one phase record theta (P,), 2 top_m < P: shape (top_m,)."""
    th = np.ascontiguousarray(theta, dtype=np.float64)
    p = th.size
    if not 1 <= top_m < (p + 1) // 2:
        raise ValueError(f"m up to {top_m} needs more than {2 * top_m} phase points, have {p}")
    kernels = _kernels()
    # the expansion's rounding scales with sum(phi^2): a drifting rate's quadratic phase is taken out first and
    # its part of each S(m) added back exactly (second differences of a quadratic are the same at every k)
    phi, curve = _without_quadratic(th)
    squares = np.empty((2, p + 1))
    kernels.prefix_sums(phi * phi, squares[0], squares[1])
    phases = np.empty((2, p + 1))
    kernels.prefix_sums(phi, phases[0], phases[1])
    auto = _autocorrelation(phi, 2 * top_m + 1)
    ends = _end_sums(phi, top_m + 1)[:, 1:]
    head, tail = np.ascontiguousarray(ends[0]), np.ascontiguousarray(ends[1])
    s = np.empty(top_m)
    size = np.empty(top_m)
    kernels.combine(squares, phases, auto, head, tail, curve, s, size)
    # where rounding could matter, sum directly: the FFT's error bound, and one rounding of each term, against
    # the value it gives
    bound = _FFT_ROUNDING * (squares[0, p] + squares[1, p]) + 4 * _EPS * size
    direct = np.flatnonzero(np.abs(s) * REL_ROUNDING < bound)
    if direct.size:
        m = direct + 1
        exact = np.empty(m.size)
        kernels.sums(phi, m, curve * m.astype(np.float64) ** 2, exact)
        s[direct] = exact
    return s
