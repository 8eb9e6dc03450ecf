"""The MCAP walk: the data section's records read in file order from a block of the file at a time, chunks
handed to the threaded Unpacker (walk: load_capture, verify_capture) or read one at a time on this thread
(walk_steps: a CaptureStream), every other record handled as it comes."""

from __future__ import annotations

import struct
from collections.abc import Generator, Iterator
from typing import BinaryIO

from hilstation.log.mcap_format import RECORD_HEAD, Op
from hilstation.log.reader.chunks import chunk_body, read_chunk
from hilstation.log.reader.records import WalkState, content_record
from hilstation.log.reader.unpacker import Unpacker

_READ_OPS = frozenset((Op.CHANNEL, Op.MESSAGE, Op.METADATA, Op.CHUNK, Op.DATA_END))  # other records are skipped
# what else a data section holds (schemas, message indexes, attachments): skipped unread. A record of any other
# opcode here is damage (a chunk whose opcode byte flipped): handed on so that the walk counts it malformed
_SKIPPED_OPS = frozenset((Op.HEADER, Op.SCHEMA, Op.MESSAGE_INDEX, Op.ATTACHMENT))  # the walk starts at the header


def walk(state: WalkState, f: BinaryIO, pos: int, size: int) -> tuple[int, bool]:
    """Read the data section's records from pos; returns (where reading stopped, whether the data end record
    was reached). A record cut by the end of the file ends the walk: a crash leaves the file so.

    Chunks are decompressed a group at a time on a second thread while this one reads the chunks before them
    (Unpacker): on two cores the load takes about as long as the decompression alone. Everything else is done
    here, in file order."""
    records = _DataRecords(f, pos, size)
    with Unpacker(state) as unpacker:
        for op, body in records:
            if op == Op.CHUNK:
                try:
                    chunk = chunk_body(body)
                except (struct.error, ValueError, IndexError):
                    state.bad_records += 1
                    continue
                if chunk is not None:
                    state.last_chunk_bytes = chunk.size
                unpacker.add(chunk)
                continue
            unpacker.finish()  # a record between chunks is read after the chunks before it
            if _data_record(state, op, body):
                return records.pos, True
        unpacker.finish()  # the file ends without its data end record: every complete chunk still counts
    return records.pos, False


class _DataRecords:
    """The data section's records from pos on that the reader reads (_READ_OPS, and any of an opcode a data
    section never holds, for the walk to count), as (opcode, body): the body a view of a block of the file (a
    chunk of a real-time capture is ~4 KiB: a read and a seek a record cost more than the record). The others
    are skipped unread. Iteration ends at the first record cut by the end of the file (a crash leaves the file
    so); pos is then where reading stopped, and after each record the position past it. block: the bytes read
    at a time (at least a whole record)."""

    def __init__(self, f: BinaryIO, pos: int, size: int, block: int = 256 << 10) -> None:
        self.f, self.pos, self.size, self.block_bytes = f, pos, size, block
        self.block, self.base = memoryview(b""), pos  # the file's bytes [base, base + len(block))
        f.seek(pos)

    def __iter__(self) -> Iterator[tuple[int, memoryview]]:
        while self.pos + 9 <= self.size:
            if not self._have(9):
                return
            op, length = RECORD_HEAD.unpack_from(self.block, self.pos - self.base)
            end = self.pos + 9 + length
            if end > self.size:
                return
            if op not in _READ_OPS and op in _SKIPPED_OPS:
                self.pos = end
                continue
            if not self._have(9 + length):
                return
            body = self.block[self.pos - self.base + 9 : end - self.base]
            self.pos = end
            yield op, body

    def _have(self, need: int) -> bool:
        """Whether the block holds `need` bytes from pos, reading a block from pos when it does not (the tail of
        the last one is read again rather than joined)."""
        if self.pos + need <= self.base + len(self.block):
            return True
        if self.pos != self.base + len(self.block):
            self.f.seek(self.pos)
        self.block, self.base = memoryview(self.f.read(max(self.block_bytes, need))), self.pos
        return len(self.block) >= need


def walk_steps(state: WalkState, f: BinaryIO, pos: int, size: int) -> Generator[None, None, tuple[int, bool]]:
    """The walk chunk by chunk on this thread, pausing after every chunk (what a stream hands on before the next is
    read); read in small blocks, since a stream holds one chunk at a time."""
    records = _DataRecords(f, pos, size, block=64 << 10)
    for op, body in records:
        if _data_record(state, op, body):
            return records.pos, True
        if op == Op.CHUNK:
            yield
    return records.pos, False


def _data_record(state: WalkState, op: int, body: memoryview) -> bool:
    """Handle one record of the data section (a chunk read here: a stream's walk); True at the data end record.
    A record whose inner lengths do not fit it, or of an opcode no data section holds, is counted malformed."""
    try:
        if op == Op.CHUNK:
            read_chunk(state, body)
        else:
            content_record(state, op, body)
        if op == Op.DATA_END:
            if len(body) != 4:  # its CRC alone: a record of another length is another record's damaged opcode
                raise ValueError(f"a data end record of {len(body)} bytes")
            (state.data_crc,) = struct.unpack_from("<I", body)
            return True
        if op not in _READ_OPS:
            raise ValueError(f"a record of opcode {op:#04x} in the data section")
    except (struct.error, ValueError, IndexError):
        state.bad_records += 1
    return False
