"""An MCAP writer for the capture's hot path: messages appended as packed bytes, many at once.

The file it writes is the one the mcap library's Writer writes for the same calls, byte for byte
(tests/log/test_mcap_writer.py holds it to that): zstd chunks with their CRC, schemas and channels in the
first chunk, a message index per channel after each chunk, and the summary (schemas, channels,
statistics, chunk, attachment and metadata indexes, summary offsets) with its CRC in the footer. What
differs is the cost: the library builds a Message object and writes it field by field, about 28 us a
sample; here a message is one struct pack (`add_message`) and a block of fixed-size samples one numpy
fill (`add_messages`).
"""

from __future__ import annotations

import array
import functools
import struct
import sys
import zlib
from dataclasses import dataclass, field
from typing import IO

import numpy as np
import numpy.typing as npt
import zstandard

from hilstation.log.mcap_format import CHUNK_HEAD, MAGIC, RECORD_HEAD, SUMMARY_OFFSET, Op

_MESSAGE = struct.Struct("<BQHIQQ")  # record head, channel id, sequence, log time, publish time
MESSAGE_OVERHEAD = _MESSAGE.size  # 31: the bytes a message record adds to its data
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])
_NATIVE_ENTRY = np.dtype([("log_time", "=u8"), ("offset", "=u8")])  # as array("Q") holds them

U8 = npt.NDArray[np.uint8]
I64 = npt.NDArray[np.int64]


def _string(s: str) -> bytes:
    b = s.encode()
    return _U32.pack(len(b)) + b


def _string_map(values: dict[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in values.items())
    return _U32.pack(len(body)) + body


def record(opcode: int, body: bytes) -> bytes:
    """One MCAP record: opcode, length, body."""
    return RECORD_HEAD.pack(opcode, len(body)) + body


@dataclass
class _Chunk:
    """The open chunk: its records, and per channel the (log time, offset) of each message in it."""

    records: bytearray = field(default_factory=bytearray)
    index: dict[int, array.array[int]] = field(default_factory=dict)  # channel -> log time, offset, ... (u64)
    start_ns: int = 0
    end_ns: int = 0
    messages: int = 0

    def entries(self, channel_id: int) -> array.array[int]:
        found = self.index.get(channel_id)
        if found is None:
            found = self.index[channel_id] = array.array("Q")
        return found

    def note(self, n: int, start_ns: int, end_ns: int) -> None:
        self.start_ns = start_ns if self.messages == 0 else min(self.start_ns, start_ns)
        self.end_ns = max(self.end_ns, end_ns)
        self.messages += n


@dataclass
class _Totals:
    messages: int = 0
    start_ns: int = 0
    end_ns: int = 0
    per_channel: dict[int, int] = field(default_factory=dict)

    def note(self, channel_id: int, n: int, start_ns: int, end_ns: int) -> None:
        self.start_ns = start_ns if self.messages == 0 else min(self.start_ns, start_ns)
        self.end_ns = max(self.end_ns, end_ns)
        self.messages += n
        self.per_channel[channel_id] = self.per_channel.get(channel_id, 0) + n


class McapWriter:
    """Writes one MCAP stream. start(), register schemas and channels, add messages and metadata, finish().

    Times are nanoseconds (u64). chunk_size: a chunk is closed once its records pass this many bytes; flush()
    closes it at any time (the capture does so every second, for durability).
    """

    def __init__(self, stream: IO[bytes], *, chunk_size: int = 1 << 20, data_crc: bool = True) -> None:
        """data_crc: write the data section's CRC-32 in the data end record (MCAP's data_section_crc: what tells
        a damaged metadata record, which no chunk CRC covers); False writes 0 (none), as files before it did."""
        self._stream = stream
        self._data_crc: int | None = 0 if data_crc else None
        self._chunk_size = chunk_size
        self._chunk = _Chunk()
        self._schemas: list[bytes] = []  # their records, for the summary
        self._channels: list[bytes] = []
        self._totals = _Totals()
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._metadata_count = 0
        self._offset = 0  # bytes written to the stream

    def _write(self, data: bytes | bytearray) -> None:
        self._stream.write(data)
        self._offset += len(data)
        if self._data_crc is not None:
            self._data_crc = zlib.crc32(data, self._data_crc)  # the data section, magic included, to the data end

    def start(self, profile: str, library: str) -> None:
        self._write(MAGIC + record(Op.HEADER, _string(profile) + _string(library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema_id = len(self._schemas) + 1
        rec = record(Op.SCHEMA, _U16.pack(schema_id) + _string(name) + _string(encoding) + _U32.pack(len(data)) + data)
        self._schemas.append(rec)
        self._chunk.records += rec
        self._close_chunk_if_full()
        return schema_id

    def register_channel(
        self, topic: str, message_encoding: str, schema_id: int, metadata: dict[str, str] | None = None
    ) -> int:
        channel_id = len(self._channels) + 1
        body = (
            _U16.pack(channel_id)
            + _U16.pack(schema_id)
            + _string(topic)
            + _string(message_encoding)
            + _string_map(metadata or {})
        )
        rec = record(Op.CHANNEL, body)
        self._channels.append(rec)
        self._chunk.records += rec
        self._close_chunk_if_full()
        return channel_id

    def add_message(
        self, channel_id: int, log_time_ns: int, data: bytes, publish_time_ns: int, sequence: int = 0
    ) -> None:
        """One message (sequence: u32)."""
        chunk = self._chunk
        entries = chunk.entries(channel_id)
        entries.append(log_time_ns)
        entries.append(len(chunk.records))
        chunk.records += _MESSAGE.pack(Op.MESSAGE, 22 + len(data), channel_id, sequence, log_time_ns, publish_time_ns)
        chunk.records += data
        chunk.note(1, log_time_ns, log_time_ns)
        self._totals.note(channel_id, 1, log_time_ns, log_time_ns)
        self._close_chunk_if_full()

    def add_messages(self, channel_id: int, log_time_ns: I64, publish_time_ns: I64, sequence: I64, data: U8) -> None:
        """Many messages of one channel, in order: data (n, L) uint8, one row a message; the others (n,)."""
        n, width = data.shape
        if n == 0:
            return
        rows = np.empty(n, dtype=_message_dtype(width))
        rows["op"] = Op.MESSAGE
        rows["length"] = 22 + width
        rows["channel"] = channel_id
        rows["sequence"] = sequence
        rows["log_time"] = log_time_ns
        rows["publish_time"] = publish_time_ns
        rows["data"] = data
        chunk = self._chunk
        entries = np.empty(n, dtype=_INDEX_ENTRY)
        entries["log_time"] = log_time_ns
        entries["offset"] = len(chunk.records) + np.arange(n, dtype=np.uint64) * np.uint64(MESSAGE_OVERHEAD + width)
        chunk.records += rows.tobytes()
        chunk.entries(channel_id).frombytes(entries.astype(_NATIVE_ENTRY, copy=False).tobytes())
        start, end = int(log_time_ns.min()), int(log_time_ns.max())
        chunk.note(n, start, end)
        self._totals.note(channel_id, n, start, end)
        self._close_chunk_if_full()

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        """A metadata record, outside any chunk (the open chunk stays open)."""
        rec = record(Op.METADATA, _string(name) + _string_map(values))
        self._metadata_indexes.append(
            record(Op.METADATA_INDEX, _U64.pack(self._offset) + _U64.pack(len(rec)) + _string(name))
        )
        self._metadata_count += 1
        self._write(rec)

    def _close_chunk_if_full(self) -> None:
        if len(self._chunk.records) > self._chunk_size:
            self._close_chunk()

    def _close_chunk(self) -> None:
        chunk = self._chunk
        if chunk.messages == 0:
            return  # like the library: schemas and channels wait for the first message's chunk
        raw = bytes(chunk.records)
        compressed = zstandard.compress(raw)
        head = CHUNK_HEAD.pack(chunk.start_ns, chunk.end_ns, len(raw), zlib.crc32(raw))
        chunk_record = record(Op.CHUNK, head + _string("zstd") + _U64.pack(len(compressed)) + compressed)
        chunk_start = self._offset
        self._write(chunk_record)
        index_start = self._offset
        offsets = bytearray()
        index_records = bytearray()
        for channel_id, entries in chunk.index.items():
            offsets += _U16.pack(channel_id) + _U64.pack(index_start + len(index_records))
            if sys.byteorder == "big":
                entries.byteswap()  # MCAP is little-endian
            body = entries.tobytes()
            index_records += record(Op.MESSAGE_INDEX, _U16.pack(channel_id) + _U32.pack(len(body)) + body)
        self._write(index_records)
        self._chunk_indexes.append(
            record(
                Op.CHUNK_INDEX,
                struct.pack("<QQQQ", chunk.start_ns, chunk.end_ns, chunk_start, len(chunk_record))
                + _U32.pack(len(offsets))
                + offsets
                + _U64.pack(len(index_records))
                + _string("zstd")
                + _U64.pack(len(compressed))
                + _U64.pack(len(raw)),
            )
        )
        self._chunk = _Chunk()

    def flush(self) -> None:
        """Close the open chunk (if it holds a message) and flush the stream (no fsync)."""
        self._close_chunk()
        self._stream.flush()

    def finish(self) -> None:
        """Close the open chunk and write the data end, the summary and the footer. The stream stays open."""
        self._close_chunk()
        crc = self._data_crc or 0
        self._data_crc = None  # the data section ends here
        self._write(record(Op.DATA_END, _U32.pack(crc)))
        summary_start = self._offset
        summary = bytearray()
        offsets = bytearray()

        def group(opcode: int, records: list[bytes]) -> None:
            start = len(summary)
            for r in records:
                summary.extend(r)
            offsets.extend(
                record(Op.SUMMARY_OFFSET, SUMMARY_OFFSET.pack(opcode, summary_start + start, len(summary) - start))
            )

        group(Op.SCHEMA, self._schemas)
        group(Op.CHANNEL, self._channels)
        group(Op.STATISTICS, [self._statistics()])
        group(Op.CHUNK_INDEX, self._chunk_indexes)
        group(Op.ATTACHMENT_INDEX, [])
        group(Op.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + len(summary)
        summary += offsets
        footer_head = struct.pack("<BQQQ", Op.FOOTER, 20, summary_start if summary else 0, summary_offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self._write(summary + footer_head + _U32.pack(crc) + MAGIC)
        self._stream.flush()

    def _statistics(self) -> bytes:
        t = self._totals
        counts = b"".join(_U16.pack(c) + _U64.pack(n) for c, n in t.per_channel.items())
        body = struct.pack(
            "<QHIIIIQQ",
            t.messages,
            len(self._schemas),
            len(self._channels),
            0,
            self._metadata_count,
            len(self._chunk_indexes),
            t.start_ns,
            t.end_ns,
        )
        return record(Op.STATISTICS, body + _U32.pack(len(counts)) + counts)


@functools.cache
def _message_dtype(width: int) -> np.dtype[np.void]:
    """A message record with `width` bytes of data, packed (no alignment), as numpy lays it out."""
    return np.dtype(
        [
            ("op", "u1"),
            ("length", "<u8"),
            ("channel", "<u2"),
            ("sequence", "<u4"),
            ("log_time", "<u8"),
            ("publish_time", "<u8"),
            ("data", "u1", (width,)),
        ]
    )
