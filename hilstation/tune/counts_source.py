"""The counts a search runs on: a stationary recording's raw counts, read as often as wanted, never needed
whole (pure).

The search reads a counts source three ways: its first samples (the noise the manoeuvres are built on), its
means, and the whole of it once per worker as consecutive blocks. Counts in memory (CountsInMemory) are one
way to give them; a capture file read a chunk at a time (log/counts.py) is another, whose memory does not
grow with the capture's length. (A "record" is the calibration record alone: calib/record_model.py.)
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
Counts = npt.NDArray[np.int64]


class CountsSource(Protocol):
    """Gyro and accelerometer counts (N, 3) of a stationary recording."""

    @property
    def samples(self) -> int:
        """N."""
        ...

    @property
    def mean_counts(self) -> tuple[F64, F64]:
        """The whole recording's gyro and accelerometer means (3,) each, rounded to counts."""
        ...

    def head(self, n: int) -> tuple[Counts, Counts]:
        """The first min(n, N) samples, (n, 3) int64 each."""
        ...

    def blocks(self, size: int) -> Iterator[tuple[Counts, Counts]]:
        """All N samples in order, as consecutive (B, 3) int64 blocks of `size` (the last may be shorter)."""
        ...

    def temperature_blocks(self, size: int) -> Iterator[Counts]:
        """The die temperature's counts in the same blocks as blocks(size), (B,) int64 (ValueError: none)."""
        ...


@dataclass(frozen=True)
class CountsInMemory:
    """Counts held in memory: (N, 3) of any integer type (a capture's int16 columns, uncopied)."""

    gyro_raw: npt.NDArray[np.integer]
    accel_raw: npt.NDArray[np.integer]
    temp_raw: npt.NDArray[np.integer] | None = None  # (N,) the die temperature's counts, when there are any

    @property
    def samples(self) -> int:
        return int(self.gyro_raw.shape[0])

    @functools.cached_property
    def mean_counts(self) -> tuple[F64, F64]:
        """Exact integer sums divided once, as a streamed source computes them."""
        return _rounded_mean(self.gyro_raw), _rounded_mean(self.accel_raw)

    def head(self, n: int) -> tuple[Counts, Counts]:
        return np.asarray(self.gyro_raw[:n], dtype=np.int64), np.asarray(self.accel_raw[:n], dtype=np.int64)

    def blocks(self, size: int) -> Iterator[tuple[Counts, Counts]]:
        for start in range(0, self.samples, size):  # a view converted block by block, never whole
            yield (
                np.asarray(self.gyro_raw[start : start + size], dtype=np.int64),
                np.asarray(self.accel_raw[start : start + size], dtype=np.int64),
            )

    def temperature_blocks(self, size: int) -> Iterator[Counts]:
        if self.temp_raw is None:
            raise ValueError("these counts carry no die temperature")
        for start in range(0, self.samples, size):
            yield np.asarray(self.temp_raw[start : start + size], dtype=np.int64)


def _rounded_mean(raw: npt.NDArray[np.integer]) -> F64:
    return rounded_mean_of_sums(raw.sum(axis=0, dtype=np.int64), int(raw.shape[0]))


def rounded_mean_of_sums(sums: npt.NDArray[np.int64], n: int) -> F64:
    """Means rounded to counts from exact per-axis sums over n samples, as CountsInMemory computes them."""
    return np.round(np.asarray(sums, dtype=np.int64) / max(n, 1))
