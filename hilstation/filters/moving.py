"""Causal (trailing) moving median and moving average over integer sensor counts.

Both keep the last n-1 inputs as state. After a reset the window is pre-filled with the first input, so
the output starts at the first value instead of ramping up from zero (what the firmware does at boot and
when a window length changes). A trailing window of n samples delays a signal by (n-1)/2 samples; a step
through a median of n appears (n-1)//2 samples later.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]
F32Array = npt.NDArray[np.float32]


class _Window:
    """The last n-1 inputs of each axis, pre-filled with the first input after a reset."""

    def __init__(self, length: int) -> None:
        if length < 1:
            raise ValueError(f"window length must be at least 1, got {length}")
        self.length = length
        self._history: IntArray | None = None

    def reset(self) -> None:
        self._history = None

    def extend(self, block: IntArray) -> IntArray:
        """history + block, shape (n-1+B, axes); updates the history to the block's tail."""
        if self._history is None:
            self._history = np.repeat(block[:1], self.length - 1, axis=0)
        ext = np.concatenate([self._history, block], axis=0)
        self._history = ext[ext.shape[0] - (self.length - 1) :]
        return ext


_NETWORK_MAX = 15  # up to this length the median comes from a sorting network of whole-array min/max


def _narrowest(x: IntArray) -> npt.NDArray[np.signedinteger]:
    for dtype in (np.int16, np.int32):
        info = np.iinfo(dtype)
        if x.size == 0 or (int(x.min()) >= info.min and int(x.max()) <= info.max):
            return x.astype(dtype)
    return x


def _network_median(rows: list[npt.NDArray[np.signedinteger]]) -> npt.NDArray[np.signedinteger]:
    """The lower middle value, element by element, of n equally shaped arrays: an odd-even transposition
    network of compare-exchanges on whole arrays (n(n-1)/2 of them, each two vectorised passes), much faster
    than partitioning a window per sample when n is small. Exact: it only moves values."""
    n = len(rows)
    a = [r.copy() for r in rows]
    tmp = np.empty_like(a[0])
    for rnd in range(n):
        for i in range(rnd % 2, n - 1, 2):
            np.minimum(a[i], a[i + 1], out=tmp)
            np.maximum(a[i], a[i + 1], out=a[i + 1])
            a[i], tmp = tmp, a[i]
    return a[(n - 1) // 2]


class CausalMedian:
    """Trailing moving median of `length` samples; for even lengths the lower middle value.

    Works on integer counts, so the result is exact (an input value, never an average of two).
    """

    def __init__(self, length: int) -> None:
        self._window = _Window(length)

    @property
    def length(self) -> int:
        return self._window.length

    def reset(self) -> None:
        self._window.reset()

    def process(self, block: npt.ArrayLike) -> IntArray:
        """block: integer counts, shape (B,) or (B, axes). Returns the medians, same shape, int64."""
        x = np.asarray(block, dtype=np.int64)
        flat = x.reshape(x.shape[0], -1)
        if flat.shape[0] == 0:
            return x.copy()
        n = self.length
        if n == 1:
            self._window.extend(flat)
            return x.copy()
        ext = self._window.extend(flat)
        b = flat.shape[0]
        if n > _NETWORK_MAX:
            windows = np.lib.stride_tricks.sliding_window_view(ext, n, axis=0)  # (B, axes, n)
            out = np.partition(windows, (n - 1) // 2, axis=-1)[..., (n - 1) // 2]
            return out.reshape(x.shape)
        narrow = _narrowest(ext)  # sensor counts fit 16 bits: the network runs 4x faster on them than on int64
        return _network_median([narrow[i : i + b] for i in range(n)]).astype(np.int64).reshape(x.shape)


class CausalAverage:
    """Trailing moving average of `length` integer samples.

    The firmware keeps an exact integer running sum and divides once: mean = float32(sum) / float32(n),
    one correctly rounded IEEE operation, so C and Python agree bit for bit.
    """

    def __init__(self, length: int) -> None:
        self._window = _Window(length)

    @property
    def length(self) -> int:
        return self._window.length

    def reset(self) -> None:
        self._window.reset()

    def process(self, block: npt.ArrayLike) -> F32Array:
        """block: integer counts, shape (B,) or (B, axes). Returns the means as float32, same shape."""
        x = np.asarray(block, dtype=np.int64)
        flat = x.reshape(x.shape[0], -1)
        if flat.shape[0] == 0:
            return np.zeros(x.shape, dtype=np.float32)
        n = self.length
        ext = self._window.extend(flat)
        csum = np.cumsum(ext, axis=0)
        sums = csum[n - 1 :].copy()
        sums[1:] -= csum[: csum.shape[0] - n]
        # |sum| <= 64 * 32768 < 2^24: exactly representable in float32 before the one division
        out = sums.astype(np.float32) / np.float32(n)
        return out.reshape(x.shape)
