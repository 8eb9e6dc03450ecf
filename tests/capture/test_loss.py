"""Loss accounting from sequence numbers, against ground truth."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from hilstation.capture.loss import SeqEvent, SequenceTracker


@given(st.integers(0, 2**32 - 1), st.lists(st.booleans(), min_size=2, max_size=400))
def test_lost_equals_the_samples_that_did_not_arrive(start: int, kept: list[bool]) -> None:
    kept[0] = kept[-1] = True  # loss is counted between the first and last received samples
    seqs = [(start + i) % 2**32 for i, keep in enumerate(kept) if keep]
    t = SequenceTracker()
    for s in seqs:
        t.add(s)
    assert t.lost == kept.count(False)
    assert t.received == len(seqs)
    assert t.restarts == 0


def test_restart_and_duplicates_are_not_loss() -> None:
    t = SequenceTracker()
    for s in [100, 101, 103, 103, 0, 1, 2]:
        t.add(s)
    assert (t.lost, t.gaps, t.restarts, t.duplicates, t.received) == (1, 1, 1, 1, 6)


def test_wrap_is_counted_across_the_top() -> None:
    t = SequenceTracker()
    for s in [2**32 - 2, 2**32 - 1, 1]:
        t.add(s)
    assert (t.lost, t.restarts) == (1, 0)


def test_a_known_new_boot_is_a_restart_even_when_its_counter_is_past_the_old_one() -> None:
    t = SequenceTracker()
    for seq in range(100, 110):
        t.add(seq)
    t.new_boot()  # the board asked for a new HELLO: it booted, and has counted 786 samples since
    first = t.add(786)
    assert first.restarted and first.lost_before == 0
    assert t.add(788).lost_before == 1  # after it, gaps count again
    assert (t.restarts, t.lost, t.gaps, t.received) == (1, 1, 1, 12)


@given(
    st.integers(0, 2**32 - 1),
    st.lists(st.integers(0, 2**32 - 1), min_size=1, max_size=30),
    st.booleans(),
    st.sampled_from(["", "resumed", "new_boot"]),
)
def test_a_run_counted_at_once_counts_what_one_by_one_counts(
    first: int, seqs: list[int], consecutive: bool, pending: str
) -> None:
    if consecutive:
        seqs = [(first + 1 + i) % 2**32 for i in range(len(seqs))]
    at_once, one_by_one = SequenceTracker(), SequenceTracker()
    for t in (at_once, one_by_one):
        t.add(first)
        if pending:
            getattr(t, pending)()
    before = vars(at_once).copy()
    if at_once.add_run(np.array(seqs, dtype=np.uint32)):
        # only a plain continuation is taken at once: one by one it is no loss, restart nor duplicate
        events = [one_by_one.add(s) for s in seqs]
        assert all(e == SeqEvent(0, False, False) for e in events)
        assert vars(at_once) == vars(one_by_one)
    else:
        assert vars(at_once) == before  # nothing counted: the caller adds them one by one
        plain = not pending and all(s == first + 1 + i for i, s in enumerate(seqs))
        assert not plain
