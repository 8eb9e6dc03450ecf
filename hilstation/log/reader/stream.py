"""CaptureStream: one pass over a capture's samples a chunk at a time (the walk on the reading thread, paused
after each chunk), with load_capture's checks and verdict."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any, BinaryIO, cast

import numpy as np
import numpy.typing as npt

from hilstation.log.reader.capture import CaptureFormatError, Damage, Described
from hilstation.log.reader.file import data_start, open_capture, summary_message_count
from hilstation.log.reader.records import WalkState
from hilstation.log.reader.sinks import Pending
from hilstation.log.reader.verdict import check_samples, damage_of, verdict, with_unread
from hilstation.log.reader.walk import walk_steps


class CaptureStream(Described):
    """One pass over a capture's samples, a chunk at a time, with load_capture's checks: memory holds one
    chunk's samples whatever the capture's length (a day-long capture is 518 MB loaded whole).

    Iterate chunks() once. The metadata fills in as its records are read (a capture writes them first);
    after the pass, samples is the number of samples read and truncated says what load_capture would."""

    def __init__(self, path: Path | str, *, data_crc: bool = False) -> None:
        self.path = Path(path)
        self.data_crc = data_crc  # check the data section's CRC at the end of the pass (load_capture's data_crc)
        self.metadata: dict[str, dict[str, str]] = {}
        self.samples = 0
        self.truncated: str | None = None
        self.damage = Damage()

    def chunks(self) -> Iterator[tuple[npt.NDArray[Any], npt.NDArray[np.int64]]]:
        """Each complete chunk's samples (SAMPLE_DTYPE rows) and receive times (ns), in file order. Raises
        CaptureFormatError as load_capture would: before the first chunk for a file that is not a capture, and
        at the end for a missing capture record or for sample messages not of the layout (no chunk is handed
        on after the first of those is met)."""
        try:
            with open_capture(self.path) as f:
                yield from self._chunks(f, os.fstat(f.fileno()).st_size)
        except OSError as exc:
            raise CaptureFormatError(f"cannot read {self.path}: {exc.strerror}") from exc

    def _chunks(self, f: BinaryIO, size: int) -> Iterator[tuple[npt.NDArray[Any], npt.NDArray[np.int64]]]:
        pos = data_start(self.path, f)
        pending = Pending()
        state = WalkState(rows=pending, metadata=self.metadata)
        steps = walk_steps(state, f, pos, size)
        while True:
            try:
                next(steps)
                done = None
            except StopIteration as stop:
                done = cast(tuple[int, bool], stop.value)
            if state.odd_samples:  # not this layout: read on to count them all (load_capture's message), then refuse
                pending.chunks.clear()
                if done is None:
                    continue
                check_samples(self.path, state)
            while pending.chunks:
                samples, host_ns = pending.chunks.pop(0)
                self.samples += samples.size
                yield samples, host_ns
            if done is not None:
                self.truncated = verdict(self.path, state, f, size, done, self.samples)
                self.damage = damage_of(state, f, size, done, self.samples, data_crc=self.data_crc)
                counted = summary_message_count(f, size) if done[1] else None
                self.damage = with_unread(self.damage, state, counted, self.samples)  # as load_capture checks it
                return
