"""A chunk record: its header read, its bytes decompressed and checked against its CRC, its records walked and
its samples handed to the walk's sink."""

from __future__ import annotations

import struct
import zlib
from typing import NamedTuple

# lz4: a compression MCAP writers offer (mcap's own Writer among them); hilstation writes zstd
import lz4.frame  # type: ignore[import-untyped]
import numpy as np
import numpy.typing as npt
import zstandard

from hilstation.log.mcap_format import CHUNK_HEAD, RECORD_HEAD, Op
from hilstation.log.reader.capture import CaptureFormatError
from hilstation.log.reader.chunk_finder import chunk_runs, run_records, sample_run
from hilstation.log.reader.records import WalkState, content_record, device_clock, read_string
from hilstation.log.reader.sample_record import PREFIX_BYTES, SAMPLE_RECORD_LEN, SAMPLE_RECORD_STEP

ZSTD = zstandard.ZstdDecompressor()

# the writer closes a chunk at 64 MiB (log/writer.py); a header claiming more than this is damaged
MAX_CHUNK_BYTES = 256 << 20


def decompress(kind: str, data: memoryview, size: int) -> bytes:
    """A chunk's compressed bytes decompressed (size: what its header says they decompress to); the errors of
    the decompressor for damaged bytes, CaptureFormatError for a compression the reader does not know."""
    if kind == "":
        return bytes(data)
    if kind == "zstd":
        return ZSTD.decompress(bytes(data), max_output_size=size)
    if kind == "lz4":
        return bytes(lz4.frame.decompress(bytes(data)))
    raise CaptureFormatError(f"unsupported chunk compression {kind!r}")


def chunk_records(state: WalkState, data: bytes) -> npt.NDArray[np.uint8]:
    """Walk a decompressed chunk's records: the sample records met, a row of bytes each; the other records
    handled (content_record). The guessing walk (chunk_runs) first, this exact one where it cannot be used."""
    guessed = chunk_runs(state, data)
    if guessed is not None:
        return guessed
    view = memoryview(data)
    array = np.frombuffer(data, dtype=np.uint8)
    prefix: npt.NDArray[np.uint8] | None = None
    pos = 0
    end = len(data)
    samples: list[tuple[int, int]] = []
    sample_channel = state.sample_channel
    while pos + 9 <= end:
        op, length = RECORD_HEAD.unpack_from(view, pos)
        body_start = pos + 9
        if body_start + length > end:
            break
        if (
            op == Op.MESSAGE
            and length == SAMPLE_RECORD_LEN
            and sample_channel is not None
            and view[body_start] | view[body_start + 1] << 8 == sample_channel
        ):
            # the hot path: a run of samples (remember where the first payload starts and how many follow)
            if prefix is None:
                prefix = array[pos : pos + PREFIX_BYTES].copy()
            run = sample_run(array, pos, end, prefix)
            samples.append((pos, run))
            pos += run * SAMPLE_RECORD_STEP
            continue
        try:
            content_record(state, op, view[body_start : body_start + length])
        except (struct.error, ValueError, IndexError):
            state.bad_records += 1
        if op == Op.CHANNEL:
            sample_channel = state.sample_channel
        pos = body_start + length
    return run_records(data, samples)


class ChunkBody(NamedTuple):
    """A chunk record's header fields and its compressed bytes (a view of the record). A named tuple, not a
    frozen dataclass: one is made for every chunk, 86,400 a day, and a frozen dataclass takes 3x as long."""

    kind: str  # compression: "zstd", "lz4" or "" (none)
    data: memoryview
    size: int  # uncompressed
    crc: int  # of the uncompressed bytes; 0: none written


_ZSTD_NAME = struct.pack("<I", 4) + b"zstd"  # the compression field of every chunk hilstation writes


def chunk_body(body: memoryview) -> ChunkBody | None:
    """The chunk's fields, or None for a header no capture writes (a chunk claiming more than MAX_CHUNK_BYTES:
    damaged, and it would be allocated). Raises struct.error or ValueError for one whose lengths do not fit."""
    _start, _end, size, crc = CHUNK_HEAD.unpack_from(body)
    at = CHUNK_HEAD.size
    if body[at : at + len(_ZSTD_NAME)] == _ZSTD_NAME:
        kind, p = "zstd", at + len(_ZSTD_NAME)
    else:
        kind, p = read_string(body, at)
    (n,) = struct.unpack_from("<Q", body, p)
    if size > MAX_CHUNK_BYTES:
        return None
    return ChunkBody(kind, body[p + 8 : p + 8 + n], size, crc)


def read_chunk(state: WalkState, body: memoryview) -> None:
    """A chunk record read on this thread (a stream's walk; load_capture's goes through the Unpacker)."""
    chunk = chunk_body(body)
    if chunk is None:
        state.bad_chunks += 1
        return
    state.last_chunk_bytes = chunk.size
    try:
        raw = decompress(chunk.kind, chunk.data, chunk.size)
    except (zstandard.ZstdError, RuntimeError, ValueError, MemoryError):
        state.bad_chunks += 1  # compressed bytes damaged: nothing in this chunk can be trusted
        return
    chunk_contents(state, raw, chunk.crc)


def chunk_contents(state: WalkState, raw: bytes, crc: int) -> None:
    """A decompressed chunk: checked against its CRC, its records read, its samples copied out."""
    if crc and zlib.crc32(raw) != crc:
        state.bad_chunks += 1  # a chunk torn by a crash: its CRC tells, skip it
        return
    records = chunk_records(state, raw)
    if records.size:
        # the chunk's bytes are let go right after
        state.rows.add(records, receive_time_in_publish=device_clock(state))
        state.chunks += 1


def checked_contents(state: WalkState, raw: bytes, crc: int) -> None:
    """chunk_contents, a chunk whose records cannot be read counted as one malformed record."""
    try:
        chunk_contents(state, raw, crc)
    except (struct.error, ValueError, IndexError):
        state.bad_records += 1  # as the walk counts a chunk record it cannot read
