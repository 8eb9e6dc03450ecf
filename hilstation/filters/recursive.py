"""Low-order recursive (IIR) filters over the rows of an array, compiled (pure).

The tuner runs every pre-filtered signal of a record through the fusion stage's two paths, once per setting:
thousands of rows of a first- or second-order filter. scipy's lfilter does this at about 4 ns per sample,
one row at a time, each sample waiting on the last. Here four rows advance together, so their recursions
overlap in the processor's pipeline: about 0.8 ns per sample, with the same direct form II transposed
arithmetic as lfilter, in the same order (no fast-math), so the outputs are lfilter's to the last bit.

The kernels are compiled by numba on first use and cached on disk (the next process loads them in about
0.1 s); compile_kernels() does that before a fork so that workers inherit them. numba itself (0.15 s to
import) is imported then too, not with this module: the TUI and the commands that never tune do not pay it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import cast

import numpy as np
import numpy.typing as npt

from hilstation.filters.iir import lfilter
from hilstation.jit import load_numba

F64 = npt.NDArray[np.float64]
Kernel = Callable[[float, float, float, float, float, F64, F64, bool], tuple[F64, F64, F64, F64]]


def _rows_order2(  # noqa: PLR0917 (a kernel: four lanes spelled out)
    b0: float, b1: float, b2: float, a1: float, a2: float, x: F64, zi: F64, sums: bool
) -> tuple[F64, F64, F64, F64]:
    """y = (b0 + b1 z^-1 + b2 z^-2) / (1 + a1 z^-1 + a2 z^-2) x along each row of x (R, B), from state zi
    (R, 2), direct form II transposed, rows four at a time: (y, final state, and with sums each row's sum
    of y and of y^2 (R,), else zeros)."""
    rows, n = x.shape
    y = np.empty_like(x)
    zf = np.empty((rows, 2))
    total = np.zeros(rows)
    square = np.zeros(rows)
    r = 0
    while r + 4 <= rows:
        p0, q0, s0, w0 = zi[r, 0], zi[r, 1], 0.0, 0.0
        p1, q1, s1, w1 = zi[r + 1, 0], zi[r + 1, 1], 0.0, 0.0
        p2, q2, s2, w2 = zi[r + 2, 0], zi[r + 2, 1], 0.0, 0.0
        p3, q3, s3, w3 = zi[r + 3, 0], zi[r + 3, 1], 0.0, 0.0
        for t in range(n):
            x0, x1, x2, x3 = x[r, t], x[r + 1, t], x[r + 2, t], x[r + 3, t]
            y0 = b0 * x0 + p0
            y1 = b0 * x1 + p1
            y2 = b0 * x2 + p2
            y3 = b0 * x3 + p3
            p0 = q0 + b1 * x0 - a1 * y0
            p1 = q1 + b1 * x1 - a1 * y1
            p2 = q2 + b1 * x2 - a1 * y2
            p3 = q3 + b1 * x3 - a1 * y3
            q0 = b2 * x0 - a2 * y0
            q1 = b2 * x1 - a2 * y1
            q2 = b2 * x2 - a2 * y2
            q3 = b2 * x3 - a2 * y3
            y[r, t], y[r + 1, t], y[r + 2, t], y[r + 3, t] = y0, y1, y2, y3
            if sums:
                s0 += y0
                s1 += y1
                s2 += y2
                s3 += y3
                w0 += y0 * y0
                w1 += y1 * y1
                w2 += y2 * y2
                w3 += y3 * y3
        zf[r, 0], zf[r, 1], total[r], square[r] = p0, q0, s0, w0
        zf[r + 1, 0], zf[r + 1, 1], total[r + 1], square[r + 1] = p1, q1, s1, w1
        zf[r + 2, 0], zf[r + 2, 1], total[r + 2], square[r + 2] = p2, q2, s2, w2
        zf[r + 3, 0], zf[r + 3, 1], total[r + 3], square[r + 3] = p3, q3, s3, w3
        r += 4
    while r < rows:
        p, q, s, w = zi[r, 0], zi[r, 1], 0.0, 0.0
        for t in range(n):
            xt = x[r, t]
            yt = b0 * xt + p
            p = q + b1 * xt - a1 * yt
            q = b2 * xt - a2 * yt
            y[r, t] = yt
            if sums:
                s += yt
                w += yt * yt
        zf[r, 0], zf[r, 1], total[r], square[r] = p, q, s, w
        r += 1
    return y, zf, total, square


def _rows_order1(  # noqa: PLR0917 (a kernel: four lanes spelled out)
    b0: float, b1: float, _b2: float, a1: float, _a2: float, x: F64, zi: F64, sums: bool
) -> tuple[F64, F64, F64, F64]:
    """y = (b0 + b1 z^-1) / (1 + a1 z^-1) x along each row of x (R, B) from state zi (R, 1); the second
    order's loop without its second state (a third fewer operations per sample)."""
    rows, n = x.shape
    y = np.empty_like(x)
    zf = np.empty((rows, 1))
    total = np.zeros(rows)
    square = np.zeros(rows)
    r = 0
    while r + 4 <= rows:
        p0, p1, p2, p3 = zi[r, 0], zi[r + 1, 0], zi[r + 2, 0], zi[r + 3, 0]
        s0 = s1 = s2 = s3 = w0 = w1 = w2 = w3 = 0.0
        for t in range(n):
            x0, x1, x2, x3 = x[r, t], x[r + 1, t], x[r + 2, t], x[r + 3, t]
            y0 = b0 * x0 + p0
            y1 = b0 * x1 + p1
            y2 = b0 * x2 + p2
            y3 = b0 * x3 + p3
            p0 = b1 * x0 - a1 * y0
            p1 = b1 * x1 - a1 * y1
            p2 = b1 * x2 - a1 * y2
            p3 = b1 * x3 - a1 * y3
            y[r, t], y[r + 1, t], y[r + 2, t], y[r + 3, t] = y0, y1, y2, y3
            if sums:
                s0 += y0
                s1 += y1
                s2 += y2
                s3 += y3
                w0 += y0 * y0
                w1 += y1 * y1
                w2 += y2 * y2
                w3 += y3 * y3
        zf[r, 0], zf[r + 1, 0], zf[r + 2, 0], zf[r + 3, 0] = p0, p1, p2, p3
        total[r], total[r + 1], total[r + 2], total[r + 3] = s0, s1, s2, s3
        square[r], square[r + 1], square[r + 2], square[r + 3] = w0, w1, w2, w3
        r += 4
    while r < rows:
        p, s, w = zi[r, 0], 0.0, 0.0
        for t in range(n):
            xt = x[r, t]
            yt = b0 * xt + p
            p = b1 * xt - a1 * yt
            y[r, t] = yt
            if sums:
                s += yt
                w += yt * yt
        zf[r, 0], total[r], square[r] = p, s, w
        r += 1
    return y, zf, total, square


KERNEL_ORDERS = (1, 2)


@functools.cache
def _kernel(order: int) -> Kernel:
    numba = load_numba()  # on first use: see the module's docstring

    return cast(Kernel, numba.njit(cache=True, nogil=True)(_rows_order1 if order == 1 else _rows_order2))


def _run(num: tuple[float, ...], den: tuple[float, ...], x: F64, zi: F64, sums: bool) -> tuple[F64, F64, F64, F64]:
    order = len(den) - 1
    if order not in KERNEL_ORDERS or len(num) > order + 1 or x.ndim != 2:
        out, zf = lfilter(num, den, np.asarray(x, dtype=np.float64).T, np.asarray(zi, dtype=np.float64).T)
        y = np.asarray(out.T, dtype=np.float64)
        zf = zf.T
        total, square = (y.sum(axis=1), np.einsum("ij,ij->i", y, y)) if sums else (np.zeros(0), np.zeros(0))
        return y, np.asarray(zf, dtype=np.float64), total, square
    a0 = float(den[0])
    b = [float(v) / a0 for v in num] + [0.0] * (3 - len(num))
    a = [float(v) / a0 for v in den[1:]] + [0.0] * (3 - len(den))
    xs = np.ascontiguousarray(x, dtype=np.float64)
    z = np.ascontiguousarray(zi, dtype=np.float64).reshape(xs.shape[0], order)
    return _kernel(order)(b[0], b[1], b[2], a[0], a[1], xs, z, sums)


def lfilter_rows(num: tuple[float, ...], den: tuple[float, ...], x: F64, zi: F64) -> tuple[F64, F64]:
    """scipy.signal.lfilter(num, den, x, axis=1, zi=zi) for x (R, B) float64 and zi (R, order): (y (R, B),
    final state (R, order)). Orders 1 and 2 run four rows at a time; any other order
    goes to filters/iir.py's lfilter, one row at a time."""
    y, zf, _, _ = _run(num, den, x, zi, False)
    return y, zf


def lfilter_rows_sums(num: tuple[float, ...], den: tuple[float, ...], x: F64, zi: F64) -> tuple[F64, F64, F64, F64]:
    """lfilter_rows, and each row's sum of y and sum of y^2 (R,), taken in the same pass."""
    return _run(num, den, x, zi, True)


def compile_kernels() -> None:
    """Compile (or load from the disk cache) every kernel now, e.g. before forking workers."""
    for order in KERNEL_ORDERS:
        for sums in (False, True):
            _run((1.0,) * (order + 1), (1.0,) + (0.5,) * order, np.zeros((1, 1)), np.zeros((1, order)), sums)
