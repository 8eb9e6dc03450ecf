"""Sums over trailing windows of several lengths, along the rows of an array, compiled (pure).

The tuner takes every moving average of a filtered signal at once: for each output row, the sum of the last
q samples of one source row. A running (prefix) sum per source row gives every length by one subtraction,
and the sum and sum of squares of each output row are taken in the same pass, four partial sums at a time
so that the additions overlap. Compiled by numba on first use (and imported then) and cached on disk, like
filters/recursive.py.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import cast

import numpy as np
import numpy.typing as npt

from hilstation.jit import load_numba

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
Kernel = Callable[[F64, int, I64, I64, bool], tuple[F64, F64, F64]]


def _window_sums(ext: F64, history: int, source: I64, length: I64, sums: bool) -> tuple[F64, F64, F64]:
    rows_in, width = ext.shape
    n = width - history
    run = np.empty((rows_in, width + 1))
    for m in range(rows_in):
        acc = 0.0
        row = run[m]
        row[0] = 0.0
        for t in range(width):
            acc += ext[m, t]
            row[t + 1] = acc
    rows = source.shape[0]
    out = np.empty((rows, n))
    total = np.zeros(rows)
    square = np.zeros(rows)
    for i in range(rows):
        hi = history + 1
        lo = hi - length[i]
        newer = run[source[i], hi : hi + n]
        older = run[source[i], lo : lo + n]
        o = out[i]
        for t in range(n):  # a loop of its own: it vectorises
            o[t] = newer[t] - older[t]
        if sums:
            s0 = s1 = s2 = s3 = w0 = w1 = w2 = w3 = 0.0
            t = 0
            while t + 4 <= n:
                v0, v1, v2, v3 = o[t], o[t + 1], o[t + 2], o[t + 3]
                s0 += v0
                s1 += v1
                s2 += v2
                s3 += v3
                w0 += v0 * v0
                w1 += v1 * v1
                w2 += v2 * v2
                w3 += v3 * v3
                t += 4
            while t < n:
                s0 += o[t]
                w0 += o[t] * o[t]
                t += 1
            total[i] = (s0 + s1) + (s2 + s3)
            square[i] = (w0 + w1) + (w2 + w3)
    return out, total, square


@functools.cache
def _kernel() -> Kernel:
    numba = load_numba()  # on first use: see the module's docstring

    return cast(Kernel, numba.njit(cache=True, nogil=True)(_window_sums))


def window_sums(
    ext: F64, history: int, source: npt.NDArray[np.integer], length: npt.NDArray[np.integer], *, sums: bool
) -> tuple[F64, F64, F64]:
    """For ext (M, history + B), whose first `history` columns are the samples before this block: out (G, B)
    with out[i, t] = the sum of ext[source[i], history + t - j] for j = 0 .. length[i] - 1 (length[i] <=
    history + 1); with sums, each output row's sum and sum of squares (G,), else zeros. The prefix sums are
    sequential, as numpy's cumsum."""
    if length.size and (int(length.max()) > history + 1 or int(length.min()) < 1):
        raise ValueError(f"window lengths must be 1 .. {history + 1}")
    return _kernel()(
        np.ascontiguousarray(ext, dtype=np.float64),
        history,
        np.ascontiguousarray(source, dtype=np.int64),
        np.ascontiguousarray(length, dtype=np.int64),
        sums,
    )


def compile_kernel() -> None:
    """Compile (or load from the disk cache) the kernel now, e.g. before forking workers."""
    for sums in (False, True):
        window_sums(np.zeros((1, 1)), 0, np.zeros(1, dtype=np.int64), np.ones(1, dtype=np.int64), sums=sums)
