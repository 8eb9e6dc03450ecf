"""The MCAP specification's constants that our writer (log/mcap_writer.py) and reader (log/reader/) share: the
file magic, the record opcodes and the fixed-size heads of the records both handle.

Ours and not `mcap.opcode.Opcode`: the reader is imported by commands that must not import the mcap library
(tests/test_startup.py; the reader walks the records itself), and an IntEnum member compares 5x slower than an
int in the walk's per-record tests. tests/log/test_mcap_format.py holds these to the library's values.
"""

from __future__ import annotations

import struct
from typing import Final

MAGIC: Final = b"\x89MCAP0\r\n"  # at the start of the file and at its end, after the footer


class Op:
    """MCAP record opcodes (the specification's table), plain ints."""

    HEADER: Final = 0x01
    FOOTER: Final = 0x02
    SCHEMA: Final = 0x03
    CHANNEL: Final = 0x04
    MESSAGE: Final = 0x05
    CHUNK: Final = 0x06
    MESSAGE_INDEX: Final = 0x07
    CHUNK_INDEX: Final = 0x08
    ATTACHMENT: Final = 0x09
    ATTACHMENT_INDEX: Final = 0x0A
    STATISTICS: Final = 0x0B
    METADATA: Final = 0x0C
    METADATA_INDEX: Final = 0x0D
    SUMMARY_OFFSET: Final = 0x0E
    DATA_END: Final = 0x0F


RECORD_HEAD: Final = struct.Struct("<BQ")  # every record: opcode, length of the body that follows
MESSAGE_HEAD: Final = struct.Struct("<HIQQ")  # a message's body: channel_id, sequence, log_time, publish_time
CHUNK_HEAD: Final = struct.Struct("<QQQI")  # a chunk's body: start, end, uncompressed_size, uncompressed_crc
FOOTER: Final = struct.Struct("<QQI")  # the footer's body: summary_start, summary_offset_start, summary_crc
SUMMARY_OFFSET: Final = struct.Struct("<BQQ")  # a summary offset's body: group_opcode, group_start, group_length
