"""Loading a capture into numpy, fast, including files cut short by a crash or a full disk.

The reader walks the MCAP records itself: chunks are decompressed a group at a time on a second thread
while the first reads the ones before them, and the fixed-size sample messages are copied into one structured
array a chunk at a time, instead of building a Python object per message. A file that ends mid-record (a
killed capture) gives every complete chunk and says what was cut; a file that is not a hilstation capture is
refused with the reason.

The parts, each below the ones before it:
    capture        the capture model: Capture, Described, Damage, the errors
    sample_record  the bytes of one sample message record
    sinks          where the samples found go: Rows (a load), Pending (a stream), Counted (a verify)
    records        the walk's state, and the records read one at a time (channels, metadata, messages)
    chunk_finder   the samples of a chunk found by the shape a capture writes (runs; a chunk a second)
    chunks         a chunk record: read, decompressed, checked, walked
    unpacker       the threaded unpacker: groups of chunks decompressed on a second thread
    file           the file's frame: opened, header, footer and summary, the sample bound
    walk           the MCAP walk of the data section
    verdict        what a pass concludes: refused, truncated, damaged
    load, stream   the API: load_capture and verify_capture, CaptureStream
"""

from hilstation.log.reader.capture import (
    Capture,
    CaptureFormatError,
    Damage,
    DamagedCaptureError,
    Described,
    JsonRecords,
    accept_damage,
    decode_meta,
    lost_steps,
)
from hilstation.log.reader.chunks import MAX_CHUNK_BYTES
from hilstation.log.reader.file import open_capture
from hilstation.log.reader.load import load_capture, verify_capture
from hilstation.log.reader.stream import CaptureStream

__all__ = [
    "MAX_CHUNK_BYTES",
    "Capture",
    "CaptureFormatError",
    "CaptureStream",
    "Damage",
    "DamagedCaptureError",
    "Described",
    "JsonRecords",
    "accept_damage",
    "decode_meta",
    "load_capture",
    "lost_steps",
    "open_capture",
    "verify_capture",
]
