"""What a pass over a capture concludes once its walk has stopped: CaptureFormatError for a file that is not a
capture, what was cut (truncated), and what was skipped, counted (Damage)."""

from __future__ import annotations

import dataclasses
import zlib
from pathlib import Path
from typing import BinaryIO

from hilstation.log import layout
from hilstation.log.mcap_format import MESSAGE_HEAD, RECORD_HEAD, Op
from hilstation.log.reader.capture import CaptureFormatError, Damage
from hilstation.log.reader.file import ends_with_magic
from hilstation.log.reader.records import WalkState


def check_samples(path: Path, state: WalkState) -> None:
    """CaptureFormatError if sample messages not of the layout were met."""
    if state.odd_samples:
        sizes = ", ".join(
            f"{n} of {size} bytes" if size >= 0 else f"{n} shorter than a message header"
            for size, n in sorted(state.odd_samples.items())
        )
        raise CaptureFormatError(
            f"{path}: {sum(state.odd_samples.values())} {layout.SAMPLE_TOPIC} messages are not the layout's "
            f"{layout.SAMPLE_BYTES}-byte sample ({sizes}): not a capture this hilstation can read"
        )


def damage_of(
    state: WalkState, f: BinaryIO, size: int, walked: tuple[int, bool], samples: int, *, data_crc: bool
) -> Damage:
    """The walk's skips, counted (where it stopped, whether it met the data end); with data_crc the data
    section is checked against the data end record's CRC too, when it has one (a read of the file again:
    about 5 ms an hour, which the loader itself does not spend; the commands do)."""
    end, ended = walked
    torn = size - end if not ended and end < size and not _cut_index(f, end, size, state.last_chunk_bytes) else 0
    failed = False
    if data_crc and ended and state.data_crc and not (state.bad_chunks or state.bad_records):  # else it fails anyway
        # the data section runs up to the data end record (its opcode, length and CRC)
        failed = _crc_of(f, end - RECORD_HEAD.size - 4) != state.data_crc
    return Damage(state.bad_chunks, state.bad_records, torn, samples, state.chunks, ended, failed)


def _cut_index(f: BinaryIO, end: int, size: int, chunk_bytes: int) -> bool:
    """Whether the record the walk stopped at (at end, cut by the end of the file) is one that holds no sample:
    a message index the writer puts after each chunk (a write that failed between the two), of a length the
    index of the chunk before it can have (16 bytes a message, a message at least 31 bytes of the chunk), or the
    data end record itself. Any other record, or a length no such index has (a chunk whose opcode and length
    were damaged), lost what it held."""
    f.seek(end)
    head = f.read(9)
    if len(head) < 9:
        return False  # not even the record's length: what it was cannot be told
    op, length = RECORD_HEAD.unpack(head)
    index_bound = 6 + 16 * (chunk_bytes // (RECORD_HEAD.size + MESSAGE_HEAD.size) + 1)
    return (op == Op.MESSAGE_INDEX and length <= index_bound) or (op == Op.DATA_END and size - end < 9 + 4)


def verdict(path: Path, state: WalkState, f: BinaryIO, size: int, walked: tuple[int, bool], samples: int) -> str | None:  # noqa: PLR0917
    """After the walk (where it stopped, whether it met the data end): CaptureFormatError for what is not a
    capture, else what was cut or skipped (None: nothing)."""
    end, ended = walked
    check_samples(path, state)
    if layout.META_CAPTURE not in state.metadata and ended:
        raise CaptureFormatError(f"{path} has no {layout.META_CAPTURE} record: not a hilstation capture")
    truncated = None
    if not ended:
        truncated = (
            f"the file ends at byte {size} without its index: the capture did not finish (killed, power cut "
            f"or disk full); {samples} samples in {state.chunks} complete chunks were recovered"
        )
        if state.bad_chunks:
            truncated += f", {state.bad_chunks} torn chunk(s) skipped"
        if state.bad_records:
            truncated += f", {state.bad_records} malformed record(s) skipped"
    elif not ends_with_magic(f, size, end):
        truncated = "the summary section at the end of the file is cut; every data record was complete and read"
    elif state.bad_chunks or state.bad_records:
        truncated = (
            f"{state.bad_chunks} damaged chunk(s) and {state.bad_records} malformed record(s) skipped; "
            f"{samples} samples read from the rest"
        )
    return truncated


def _crc_of(f: BinaryIO, stop: int, block: int = 64 << 10) -> int:
    """The CRC-32 of the file's bytes [0, stop), read a block at a time (memory: a block, not the file)."""
    f.seek(0)
    crc, pos = 0, 0
    while pos < stop:
        data = f.read(min(block, stop - pos))
        if not data:
            break
        crc, pos = zlib.crc32(data, crc), pos + len(data)
    return crc


def with_unread(damage: Damage, state: WalkState, counted: int | None, samples: int) -> Damage:
    """damage with the messages the summary counts (counted; None: no summary) that the pass did not read: a
    chunk read as another record (its opcode damaged) loses them without a count of its own."""
    if counted is None:
        return damage
    unread = counted - samples - sum(state.counts.values())
    return dataclasses.replace(damage, messages_unread=abs(unread))
