"""Exact loss accounting from SAMPLE sequence numbers (pure).

sample_seq counts every sample the board produced since boot (u32), so the samples lost between two
received ones are the difference minus one. A sequence number at or below the last one means the board
rebooted (its counter restarted) or a duplicate arrived; neither is counted as loss.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

SEQ_MOD = 1 << 32
# A jump this far forward is a wrap of the u32 counter only if the last value was near the top; a board
# would need 497 days at 100 Hz to wrap, so anything else is a restart.
_WRAP_WINDOW = 1 << 20


@dataclass(frozen=True, slots=True)
class SeqEvent:
    """What one sample's sequence number says."""

    lost_before: int  # samples missing just before this one
    restarted: bool  # the counter went back: the board rebooted (or the stream is from a new boot)
    duplicate: bool  # the same seq again


class SequenceTracker:
    """Feed every received sample_seq in arrival order; `lost` is the exact count of missing samples."""

    def __init__(self) -> None:
        self.last: int | None = None
        self.received = 0
        self.lost = 0
        self.gaps = 0
        self.restarts = 0
        self.duplicates = 0
        self._new_boot = False
        self._resumed = False

    def resumed(self) -> None:
        """The stream was stopped on purpose and started again: the board went on counting samples it did not
        send, so the jump to the next sample is a pause, not loss (a counter that went back is still a restart)."""
        self._resumed = True

    def new_boot(self) -> None:
        """The board is known to have booted (it asked for a new HELLO): the next sample starts a new count,
        whatever its value (a counter that restarted may already be past the old one)."""
        self._new_boot = True

    def starts_new_boot(self, seq: int) -> bool:
        """Whether add(seq) would count a restart (without counting anything)."""
        last = self.last
        if last is None:
            return False
        return self._new_boot or (seq < last and not (last > SEQ_MOD - _WRAP_WINDOW and seq < _WRAP_WINDOW))

    def add_run(self, seqs: Sequence[int] | npt.NDArray[np.integer]) -> bool:
        """Count a run of sequence numbers at once if each follows the one before it (no loss, no restart,
        no wrap, nothing pending from resumed() or new_boot()) and return True; else count nothing and
        return False (the caller adds them one by one)."""
        last = self.last
        n = len(seqs)
        if last is None or self._new_boot or self._resumed or n == 0:
            return False
        first, final = int(seqs[0]), int(seqs[-1])
        if first != last + 1 or final - first != n - 1:
            return False
        if n > 2 and not bool((np.diff(np.asarray(seqs, dtype=np.int64)) == 1).all()):
            return False
        self.received += n
        self.last = final
        return True

    def add(self, seq: int) -> SeqEvent:
        last = self.last
        if last is None:
            self.received += 1
            self.last = seq
            self._new_boot = self._resumed = False
            return SeqEvent(0, False, False)
        if self.starts_new_boot(seq):
            self._new_boot = self._resumed = False
            self.received += 1
            self.restarts += 1
            self.last = seq
            return SeqEvent(0, True, False)
        step = (seq - last) % SEQ_MOD
        if step == 0:
            self.duplicates += 1
            return SeqEvent(0, False, True)
        self.received += 1
        self.last = seq
        if self._resumed:
            self._resumed = False
            return SeqEvent(0, False, False)
        missing = step - 1
        if missing:
            self.lost += missing
            self.gaps += 1
        return SeqEvent(missing, False, False)
