"""hilstation/filters/moving.py of commit 9166412 (the median partitions a window per sample), for
benchmarks/baseline/search_v0.py. Not used by hilstation."""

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
        windows = np.lib.stride_tricks.sliding_window_view(ext, n, axis=0)  # (B, axes, n)
        k = (n - 1) // 2
        out = np.partition(windows, k, axis=-1)[..., k]
        return out.reshape(x.shape)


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
