"""A capture file's frame: opened (a regular file only), its magic and header checked before the data section,
and after it the footer, the summary's message count and the closing magic; the bound on its samples read
from the chunk headers alone."""

from __future__ import annotations

import os
import stat
import struct
from pathlib import Path
from typing import BinaryIO

from hilstation.log import layout
from hilstation.log.mcap_format import CHUNK_HEAD, FOOTER, MAGIC, RECORD_HEAD, SUMMARY_OFFSET, Op
from hilstation.log.reader.capture import CaptureFormatError
from hilstation.log.reader.records import read_string
from hilstation.log.reader.sample_record import SAMPLE_RECORD_STEP

_HEAD_BYTES = 4096  # enough for the magic and the header record (profile and library strings)
_MAX_CHUNK_RATIO = 64  # a bound on a chunk's compression ratio, for a damaged header's uncompressed size


def open_capture(path: Path) -> BinaryIO:
    """The file at path opened for reading, or CaptureFormatError for a path that is not a regular file (a FIFO,
    a directory, a device: reading one would block or mean nothing). Opened without blocking, so that a FIFO
    with no writer is refused at once rather than waited on."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise CaptureFormatError(f"cannot read {path}: {exc.strerror}") from exc
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        if stat.S_ISDIR(mode) and (path / "metadata.yaml").exists():
            raise CaptureFormatError(f"{path} is a directory, not a capture file: a ROS 2 bag; {_IMPORT_HINT}")
        kind = "a FIFO" if stat.S_ISFIFO(mode) else "a directory" if stat.S_ISDIR(mode) else "not a regular file"
        raise CaptureFormatError(f"{path} is {kind}, not a capture file: give the capture's own file")
    os.set_blocking(fd, True)
    return os.fdopen(fd, "rb")


def data_start(path: Path, f: BinaryIO) -> int:
    """Where the data records start, after the magic and a hilstation header; CaptureFormatError if not."""
    head = f.read(_HEAD_BYTES)
    if head.startswith(_ROSBAG1_MAGIC):
        raise CaptureFormatError(f"{path} is a ROS 1 bag, not a capture: {_IMPORT_HINT}")
    if not head.startswith(MAGIC):
        raise CaptureFormatError(f"{path} is not an MCAP file (it does not start with the MCAP magic)")
    pos = len(MAGIC)
    if len(head) < pos + 9 or head[pos] != Op.HEADER:
        raise CaptureFormatError(f"{path} is an MCAP file without a header record")
    try:
        profile, _ = read_string(memoryview(head), pos + 9)
    except (struct.error, ValueError):
        raise CaptureFormatError(f"{path} is an MCAP file with a damaged header record") from None
    if profile != layout.PROFILE:
        hint = f": a ROS 2 bag; {_IMPORT_HINT}" if profile == "ros2" else ""
        raise CaptureFormatError(f"{path} is an MCAP file but not a hilstation capture (profile {profile!r}){hint}")
    return pos


_ROSBAG1_MAGIC = b"#ROSBAG V2.0"
_IMPORT_HINT = "`hilstation import FILE --preset ... --out capture.mcap` converts a bag's sensor_msgs/Imu into one"


def summary_message_count(f: BinaryIO, size: int) -> int | None:
    """The number of messages a complete file's Statistics record gives (its summary, found from the footer
    through the summary offsets), or None where the file has none or it does not parse. Only what the rows are
    allocated for, so it is not trusted beyond that: a count too small grows them, one larger than the file
    could hold is refused."""
    footer = size - len(MAGIC) - RECORD_HEAD.size - FOOTER.size
    if footer <= 0:
        return None
    f.seek(footer)
    tail = f.read(RECORD_HEAD.size + FOOTER.size + len(MAGIC))
    if (
        len(tail) != size - footer
        or not tail.endswith(MAGIC)
        or RECORD_HEAD.unpack_from(tail) != (Op.FOOTER, FOOTER.size)
    ):
        return None
    _summary_start, offsets_start, _crc = FOOTER.unpack_from(tail, RECORD_HEAD.size)
    if not 0 < offsets_start < footer:
        return None
    f.seek(offsets_start)
    offsets = f.read(footer - offsets_start)
    pos = 0
    while pos + RECORD_HEAD.size + SUMMARY_OFFSET.size <= len(offsets):
        op, length = RECORD_HEAD.unpack_from(offsets, pos)
        if op != Op.SUMMARY_OFFSET or length != SUMMARY_OFFSET.size:
            return None
        group, start, group_length = SUMMARY_OFFSET.unpack_from(offsets, pos + RECORD_HEAD.size)
        if group == Op.STATISTICS and start > 0 and start + RECORD_HEAD.size + 8 <= footer:
            f.seek(start)
            head = f.read(RECORD_HEAD.size + 8)
            op, length = RECORD_HEAD.unpack_from(head)
            (count,) = struct.unpack_from("<Q", head, RECORD_HEAD.size)
            plausible = count <= size * _MAX_CHUNK_RATIO // SAMPLE_RECORD_STEP
            return int(count) if op == Op.STATISTICS and length >= 8 and length <= group_length and plausible else None
        pos += RECORD_HEAD.size + length
    return None


def sample_bound(f: BinaryIO, pos: int, size: int) -> int:
    """At most how many sample records the file's chunks hold, from their headers alone (a seek per
    record): what the rows are allocated for, so that they are not grown and copied."""
    bound = 0
    f.seek(pos)
    while pos + 9 <= size:
        head = f.read(9 + CHUNK_HEAD.size)
        if len(head) < 9:
            break
        op, length = RECORD_HEAD.unpack_from(head)
        if pos + 9 + length > size:
            break
        if op == Op.CHUNK and len(head) == 9 + CHUNK_HEAD.size:
            _start, _end, uncompressed, _crc = CHUNK_HEAD.unpack_from(head, 9)
            bound += min(uncompressed, _MAX_CHUNK_RATIO * length) // SAMPLE_RECORD_STEP
        pos += 9 + length
        f.seek(pos)
    return bound


def ends_with_magic(f: BinaryIO, size: int, end: int) -> bool:
    """Whether the file ends with the MCAP magic after the data section (which ends at end)."""
    if size - end < len(MAGIC):
        return False
    f.seek(size - len(MAGIC))
    return f.read(len(MAGIC)) == MAGIC
