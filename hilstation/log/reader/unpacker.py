"""The threaded unpacker: load_capture's chunks decompressed a group at a time on a second thread while the
reading thread reads the ones after them and copies out the samples of the ones before."""

from __future__ import annotations

import struct
import zlib
from collections import deque
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import zstandard

from hilstation.log.reader.chunk_finder import Seconds
from hilstation.log.reader.chunks import ZSTD, ChunkBody, checked_contents, decompress
from hilstation.log.reader.records import WalkState

if TYPE_CHECKING:
    from concurrent.futures import Future


class Unpacker:
    """Decompresses chunks GROUP_BYTES of compressed bytes at a time on one worker thread, at most IN_FLIGHT
    groups ahead of the reading, and hands each chunk to chunk_contents in file order on the reading thread.

    A group of zstd chunks is one call of zstandard's multi_decompress_to_buffer, which releases the GIL for the
    whole group: one decompress call a chunk would take the GIL back 3,600 times an hour against the reading
    thread (10x slower than alone, measured). A group with a damaged chunk in it is decompressed again chunk
    by chunk here, so that the damage costs that chunk only. Memory: the groups in flight (at most IN_FLIGHT + 2
    of GROUP_BYTES compressed, and their chunks decompressed), not the file."""

    GROUP_BYTES = 256 << 10
    IN_FLIGHT = 1

    def __init__(self, state: WalkState) -> None:
        self.state = state
        self.group: list[ChunkBody] = []
        self.group_bytes = 0
        self.pending: deque[tuple[list[ChunkBody], Future[_Unpacked] | None]] = deque()  # None: not zstd
        # imported here: concurrent.futures takes 6 ms to import (logging with it), and only a load needs it
        from concurrent.futures import ThreadPoolExecutor  # noqa: PLC0415

        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="hilstation-chunks")

    def __enter__(self) -> Unpacker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    def add(self, chunk: ChunkBody | None) -> None:
        if chunk is None:
            self.state.bad_chunks += 1
            return
        self.group.append(chunk)
        self.group_bytes += len(chunk.data)
        if self.group_bytes >= self.GROUP_BYTES:
            self._submit()
            while len(self.pending) > self.IN_FLIGHT:
                self._hand_on(*self.pending.popleft())

    def finish(self) -> None:
        """Hand on every chunk added so far."""
        self._submit()
        while self.pending:
            self._hand_on(*self.pending.popleft())

    def _submit(self) -> None:
        if not self.group:
            return
        group = self.group
        self.group, self.group_bytes = [], 0
        zstd = all(c.kind == "zstd" for c in group)
        self.pending.append((group, self.pool.submit(_decompress_group, group) if zstd else None))

    def _hand_on(self, group: list[ChunkBody], future: Future[_Unpacked] | None) -> None:
        try:
            segments = None if future is None else future.result()
        except (zstandard.ZstdError, ValueError, MemoryError):
            segments = None  # a damaged chunk in the group: each chunk on its own, below
        if segments is not None and segments.joined is not None:
            group_contents(self.state, group, segments.joined, segments.sizes)
            return
        if segments is not None:
            for chunk, raw in zip(group, segments.chunks, strict=True):
                checked_contents(self.state, raw, chunk.crc)
            return
        for chunk in group:
            try:
                raw = decompress(chunk.kind, chunk.data, chunk.size)
            except (zstandard.ZstdError, RuntimeError, ValueError, MemoryError):
                self.state.bad_chunks += 1  # compressed bytes damaged: nothing in this chunk can be trusted
                continue
            checked_contents(self.state, raw, chunk.crc)


def group_contents(state: WalkState, group: list[ChunkBody], joined: bytes, sizes: list[int]) -> None:
    """A decompressed group's chunks, in order, as chunk_contents would take them one by one. The chunks of a
    capture in real time (the last run's number of samples, then one STATUS ending the chunk) are found for the
    whole group at once and their samples copied out in one go (Seconds); a chunk of any other shape, and every
    chunk after it in the group, goes through chunk_contents."""
    ends = np.cumsum(sizes, dtype=np.int64)
    starts = ends - np.diff(ends, prepend=0)
    seconds = Seconds(state, joined, starts, ends)
    view = memoryview(joined)
    for i, chunk in enumerate(group):
        start, end = int(starts[i]), int(ends[i])
        if chunk.crc and zlib.crc32(view[start:end]) != chunk.crc:
            state.bad_chunks += 1  # a chunk torn by a crash: its CRC tells, skip it
            continue
        if seconds.take(i):
            continue
        seconds.flush()
        seconds.stop()  # a chunk of another shape may open a channel or change the run: the rest one by one
        checked_contents(state, joined[start:end], 0)
    seconds.flush()


class _Unpacked(NamedTuple):
    """A group's chunks decompressed: joined (one bytes, each chunk's length in sizes) for a group of many small
    chunks, read as one (group_contents); else each chunk's bytes."""

    joined: bytes | None
    sizes: list[int]
    chunks: list[bytes]


_JOIN_CHUNKS = 16  # a group of at least this many chunks is joined (a capture in real time: ~128 a group)


def _decompress_group(group: list[ChunkBody]) -> _Unpacked:
    """The zstd chunks of group decompressed in one call (on the worker thread; no Python between chunks), and
    copied out of zstandard's buffers here, so that those are let go before the reading thread takes the group."""
    sizes = struct.pack(f"={len(group)}Q", *(c.size for c in group))
    segments = ZSTD.multi_decompress_to_buffer([c.data for c in group], decompressed_sizes=sizes, threads=1)
    parts: list[Any] = [segments[i] for i in range(len(group))]  # BufferSegment: the buffer protocol, untyped
    if len(group) >= _JOIN_CHUNKS:
        return _Unpacked(b"".join(parts), [len(p) for p in parts], [])
    return _Unpacked(None, [], [p.tobytes() for p in parts])
