"""A long trace drawn as the envelope of its bins: each bin's minimum and maximum, in time order, so a line of
a few thousand points shows every excursion of an hour (360,000 points) that a plain decimation would drop."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]


def envelope(t: npt.ArrayLike, y: npt.ArrayLike, bins: int = 2000) -> tuple[F64, F64]:
    """(t, y) of shape (2 * bins,) at most: per bin of consecutive samples its minimum and its maximum, each at
    the bin's first and last time. Shorter traces come back as they are."""
    tt = np.asarray(t, dtype=np.float64)
    yy = np.asarray(y, dtype=np.float64)
    n = yy.size
    if n <= 2 * bins:
        return tt, yy
    width = n // bins
    used = width * bins
    blocks = yy[:used].reshape(bins, width)
    times = tt[:used].reshape(bins, width)
    out_y = np.column_stack([blocks.min(axis=1), blocks.max(axis=1)]).ravel()
    out_t = np.column_stack([times[:, 0], times[:, -1]]).ravel()
    if used < n:  # the tail, as one more bin
        tail = yy[used:]
        out_y = np.r_[out_y, tail.min(), tail.max()]
        out_t = np.r_[out_t, tt[used], tt[-1]]
    return out_t, out_y
