"""Our MCAP writer writes, call for call, the bytes the mcap library's Writer writes; both readers read it."""

from __future__ import annotations

import io
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from hilstation.log.mcap_writer import McapWriter

WIDTH = 44

# one call: ("schema",) | ("channel",) | ("message", channel, n, seed) | ("metadata", name) | ("flush",)
_calls = st.lists(
    st.one_of(
        st.tuples(st.just("message"), st.integers(1, 3), st.integers(1, 40), st.integers(0, 2**31)),
        st.tuples(st.just("metadata"), st.text(max_size=8)),
        st.tuples(st.just("flush")),
    ),
    max_size=25,
)


def _messages(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    log = np.sort(rng.integers(0, 2**62, n)).astype(np.int64)
    publish = rng.integers(0, 2**62, n).astype(np.int64)
    seq = rng.integers(0, 2**32, n).astype(np.int64)
    data = rng.integers(0, 256, (n, WIDTH)).astype(np.uint8)
    return log, publish, seq, data


def _write(calls: list[tuple[Any, ...]], *, ours: bool, batched: bool, chunk_size: int) -> bytes:
    out = io.BytesIO()
    w: Any = (
        McapWriter(out, chunk_size=chunk_size)
        if ours
        else Writer(out, chunk_size=chunk_size, compression=CompressionType.ZSTD, enable_data_crcs=True)
    )
    w.start(profile="hilstation", library="hilstation test")
    for k in range(3):
        schema = w.register_schema(f"s{k}", "ros2msg", f"uint8 x{k}".encode())
        w.register_channel(f"/t{k}", "cdr", schema, **({"metadata": {"k": "v"}} if k == 2 else {}))
    for call in calls:
        if call[0] == "message":
            log, publish, seq, data = _messages(call[2], call[3])
            if ours and batched:
                w.add_messages(call[1], log, publish, seq, data)
            else:
                for i in range(len(log)):
                    w.add_message(call[1], int(log[i]), data[i].tobytes(), int(publish[i]), int(seq[i]))
        elif call[0] == "metadata":
            w.add_metadata(call[1], {"a": call[1], "b": "2"})
        else:
            w.flush()
    w.finish()
    return out.getvalue()


@settings(max_examples=60, deadline=None)
@given(_calls)
def test_the_same_bytes_as_the_mcap_library_for_the_same_calls(calls: list[tuple[Any, ...]]) -> None:
    theirs = _write(calls, ours=False, batched=False, chunk_size=1 << 20)
    assert _write(calls, ours=True, batched=False, chunk_size=1 << 20) == theirs
    assert _write(calls, ours=True, batched=True, chunk_size=1 << 20) == theirs


@settings(max_examples=30, deadline=None)
@given(_calls)
def test_small_chunks_close_where_the_library_closes_them(calls: list[tuple[Any, ...]]) -> None:
    # one message at a time, a chunk closes after the message that takes it past chunk_size
    theirs = _write(calls, ours=False, batched=False, chunk_size=300)
    assert _write(calls, ours=True, batched=False, chunk_size=300) == theirs


def test_the_library_reads_every_message_back_with_its_crcs_checked() -> None:
    calls: list[tuple[Any, ...]] = [("message", 1, 500, 1), ("flush",), ("message", 2, 7, 2), ("message", 1, 300, 3)]
    data = _write(calls, ours=True, batched=True, chunk_size=1 << 20)
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    got = [
        (c.id, m.log_time, m.publish_time, m.sequence, m.data) for _, c, m in reader.iter_messages(log_time_order=False)
    ]
    want = []
    for _, channel, n, seed in calls[:1] + calls[2:]:
        log, publish, seq, rows = _messages(n, seed)
        want += [(channel, int(log[i]), int(publish[i]), int(seq[i]), rows[i].tobytes()) for i in range(n)]
    assert got == want
    summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 807 and summary.statistics.chunk_count == 2
    assert dict(summary.statistics.channel_message_counts) == {1: 800, 2: 7}
