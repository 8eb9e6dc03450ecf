"""A capture's gyro and accelerometer counts, read from its file a chunk at a time, never held whole.

What the tuner reads of a capture (tune/counts_source.py's CountsSource): its length, its means, its first samples and
all of it in blocks, once per worker. scan_capture() reads the file once for what is known only at its end
(the number of samples, the means, the samples lost, whether it was cut); CaptureCounts then reads it again
each time the samples are wanted. Memory holds a chunk and a block, so a day-long capture tunes in the
memory an hour needs.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hilstation.log.reader import CaptureFormatError, CaptureStream, Damage, Described, lost_steps
from hilstation.tune.counts_source import F64, Counts, rounded_mean_of_sums


@dataclass(frozen=True)
class CaptureScan(Described):
    """What one pass over a capture found: its metadata, how many samples it holds and lost, the exact sums
    of its counts (3,) per sensor, and what was cut (None: nothing)."""

    path: Path
    metadata: dict[str, dict[str, str]]
    samples: int
    lost_samples: int
    gyro_sum_lsb: npt.NDArray[np.int64]
    accel_sum_lsb: npt.NDArray[np.int64]
    truncated: str | None
    damage: Damage = field(default_factory=Damage)  # what the pass skipped, counted


def scan_capture(path: Path | str) -> CaptureScan:
    """One pass over a capture (load_capture's checks, the data section's CRC among them, CaptureFormatError as
    it raises them); what it skipped is in damage."""
    stream = CaptureStream(path, data_crc=True)
    gyro_sum = np.zeros(3, dtype=np.int64)
    accel_sum = np.zeros(3, dtype=np.int64)
    lost = 0
    last_seq: npt.NDArray[np.integer] | None = None  # the sequence number of the sample before this chunk
    for rows, _host_ns in stream.chunks():
        gyro_sum += rows["gyro_raw_lsb"].sum(axis=0, dtype=np.int64)
        accel_sum += rows["accel_raw_lsb"].sum(axis=0, dtype=np.int64)
        seq = rows["sample_seq"]
        before = seq[:-1] if last_seq is None else np.concatenate([last_seq, seq[:-1]])
        here = slice(1, None) if last_seq is None else slice(None)
        lost += int(lost_steps(before, seq[here], rows["host_flags"][here]).sum())
        last_seq = seq[-1:]
    return CaptureScan(
        stream.path, stream.metadata, stream.samples, lost, gyro_sum, accel_sum, stream.truncated, stream.damage
    )


class CaptureCounts:
    """The counts of a scanned capture (tune/counts_source.py's CountsSource), read from the file when wanted: the first
    `scan.samples` samples each time, whatever was appended since."""

    def __init__(self, scan: CaptureScan) -> None:
        self._scan = scan

    @property
    def samples(self) -> int:
        return self._scan.samples

    @property
    def mean_counts(self) -> tuple[F64, F64]:
        n = self._scan.samples
        return rounded_mean_of_sums(self._scan.gyro_sum_lsb, n), rounded_mean_of_sums(self._scan.accel_sum_lsb, n)

    def head(self, n: int) -> tuple[Counts, Counts]:
        n = min(n, self.samples)
        for gyro, accel in self.blocks(max(n, 1)):
            return gyro[:n], accel[:n]
        return np.zeros((0, 3), dtype=np.int64), np.zeros((0, 3), dtype=np.int64)

    def blocks(self, size: int) -> Iterator[tuple[Counts, Counts]]:
        for g, a in self._columns(size, ("gyro_raw_lsb", "accel_raw_lsb")):  # noqa: UP028 (unpacked: two columns)
            yield g, a

    def temperature_blocks(self, size: int) -> Iterator[Counts]:
        for (t,) in self._columns(size, ("temp_raw_lsb",)):
            yield t

    def _columns(self, size: int, names: tuple[str, ...]) -> Iterator[tuple[Counts, ...]]:
        """The first `samples` rows of the named columns in blocks of `size`, int64."""
        held_rows: list[list[npt.NDArray[np.integer]]] = [[] for _ in names]
        held = 0
        left = self.samples
        if left == 0:
            return
        for rows, _host_ns in CaptureStream(self._scan.path).chunks():
            take = rows[:left]
            left -= take.size
            for column, name in zip(held_rows, names, strict=True):
                column.append(take[name])
            held += take.size
            while held >= size or (left == 0 and held):
                joined = [np.concatenate(column).astype(np.int64) for column in held_rows]
                yield tuple(c[:size] for c in joined)
                held_rows = [[c[size:]] for c in joined]
                held = joined[0].shape[0] - min(size, joined[0].shape[0])
            if left == 0:
                return
        raise CaptureFormatError(
            f"{self._scan.path} changed while it was being read: it holds {self.samples - left} of the "
            f"{self.samples} samples it held before"
        )
