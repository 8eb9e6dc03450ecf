"""Runs of SAMPLE frames decoded at once (no I/O): COBS, CRC, header and payload checked with numpy.

At the board's 100 Hz a frame at a time costs nothing; a port carrying 100,000 samples a second (an
accelerated simulation, a board at 8 kHz, a backlog read in one go) needs the per-frame Python work gone.
A SAMPLE frame of the current layout is always 50 bytes on the wire (49 decoded: header 7, payload 38,
CRC 4, one COBS code byte per block of 254), so a run of 50-byte frames is one (n, 50) array:

- COBS: the code bytes form a chain from byte 0 (each points to the next); the chain's positions for all
  rows at once come from pointer doubling (6 gathers for 64 steps). A frame is valid COBS if its chain
  lands exactly on its end; its code positions decode to 0x00.
- CRC-32 per row (zlib), the header's version, type and flags, then the payload as a structured view.

A row that fails any check is not decided here: the caller sends it through the frame decoder, which
names its error exactly as it would have (and may accept it: a 50-byte frame of another type).
"""

from __future__ import annotations

import functools
import zlib
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.errors import InternalError
from hilstation.protocol.frame import MIN_BLOCK, SAMPLE_ENCODED_BYTES
from hilstation.protocol.messages import CRC_SIZE, HEADER_SIZE, PROTOCOL_MAJOR, MsgType, Sample

__all__ = ["MIN_BLOCK", "SAMPLE_ENCODED_BYTES", "SAMPLE_ROW", "SampleBlock", "decode_sample_frames"]

SAMPLE_PAYLOAD_BYTES = 38
SAMPLE_DECODED_BYTES = HEADER_SIZE + SAMPLE_PAYLOAD_BYTES + CRC_SIZE  # 49
if SAMPLE_ENCODED_BYTES != SAMPLE_DECODED_BYTES + 1:  # COBS adds one byte to a frame this short
    raise InternalError(f"a SAMPLE frame encodes to {SAMPLE_ENCODED_BYTES} bytes, not {SAMPLE_DECODED_BYTES} + 1")

# Sample's fields in payload order (PROTOCOL.md)
_PAYLOAD_FIELDS: list[tuple[str, str] | tuple[str, str, tuple[int]]] = [
    ("sample_seq", "<u4"),
    ("device_time_us", "<u8"),
    ("gyro_raw_lsb", "<i2", (3,)),
    ("accel_raw_lsb", "<i2", (3,)),
    ("temp_raw_lsb", "<i2"),
    ("sample_flags", "<u2"),
    ("param_generation", "<u2"),
    ("pitch_deg", "<f4"),
    ("roll_deg", "<f4"),
]
# one row: the frame's seq (the header's bytes 3-4), then the payload's bytes as they are on the wire
SAMPLE_ROW = np.dtype([("frame_seq", "<u2"), *_PAYLOAD_FIELDS], align=False)
if SAMPLE_ROW.itemsize != 2 + SAMPLE_PAYLOAD_BYTES:
    raise InternalError(f"SAMPLE_ROW is {SAMPLE_ROW.itemsize} bytes, not the seq's 2 + {SAMPLE_PAYLOAD_BYTES}")
_SEQ = slice(3, 5)  # in the decoded frame
_BODY = slice(HEADER_SIZE, HEADER_SIZE + SAMPLE_PAYLOAD_BYTES)

Rows = npt.NDArray[np.void]


@dataclass(frozen=True, eq=False)
class SampleBlock:
    """Consecutive SAMPLE frames (no frame flags, ack_seq 0), decoded: rows is (n,) of SAMPLE_ROW."""

    rows: Rows

    def __len__(self) -> int:
        return len(self.rows)

    def samples(self) -> Iterator[tuple[int, Sample]]:
        """(frame seq, Sample) of each row, as the frame-by-frame decoder makes them."""
        for frame_seq, seq, t_us, gyro, accel, temp, flags, gen, pitch, roll in self.rows.tolist():
            yield frame_seq, Sample(seq, t_us, tuple(gyro), tuple(accel), temp, flags, gen, pitch, roll)


@functools.cache
def _crc_tables(length: int) -> tuple[npt.NDArray[np.uint32], int]:
    """CRC-32 is affine over GF(2) for a fixed length: crc(x) = crc(0^L) ^ XOR_k T[k, x[k]], with
    T[k, b] = crc(b at k, zeros elsewhere) ^ crc(0^L). Returns (T flattened (length * 256,), crc(0^L))."""
    zero_crc = zlib.crc32(bytes(length))
    table = np.empty((length, 256), dtype=np.uint32)
    buf = bytearray(length)
    for k in range(length):
        for b in range(256):
            buf[k] = b
            table[k, b] = zlib.crc32(buf) ^ zero_crc
        buf[k] = 0
    return table.ravel(), zero_crc


def crc32_rows(data: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint32]:
    """The CRC-32 (crc.crc32) of each row of data (n, L), in a few numpy operations whatever n."""
    length = data.shape[1]
    table, zero_crc = _crc_tables(length)
    parts = table[data.astype(np.intp) + (np.arange(length, dtype=np.intp) * 256)]
    crcs: npt.NDArray[np.uint32] = np.bitwise_xor.reduce(parts, axis=1) ^ np.uint32(zero_crc)
    return crcs


def decode_sample_frames(encoded: bytes, n: int) -> tuple[npt.NDArray[np.bool_], Rows]:
    """n COBS-encoded frames of SAMPLE_ENCODED_BYTES each, concatenated (no delimiters).

    Returns (ok (n,), rows (n,) SAMPLE_ROW): ok[i] is true where frame i is a valid SAMPLE frame of this
    protocol version with no flags and ack_seq 0; rows[i] is meaningful only there."""
    enc = np.frombuffer(encoded, dtype=np.uint8).reshape(n, SAMPLE_ENCODED_BYTES)
    width = SAMPLE_ENCODED_BYTES
    # next[j]: the code byte after the one at j; 50 is the exact end, 51 past it (both absorb). Held as
    # indices into the flattened (n, 52) table, so that one fancy index follows every row's pointer.
    row_base = np.arange(n, dtype=np.intp)[:, None] * (width + 2)
    nxt = np.empty((n, width + 2), dtype=np.intp)
    nxt[:, :width] = np.minimum(np.arange(width) + enc, width + 1)
    nxt[:, width] = width
    nxt[:, width + 1] = width + 1
    jump = (nxt + row_base).ravel()
    chain = row_base
    end = row_base[:, 0] + width
    for step in range(6):  # chain[:, k] = next^k(0) for k < 64; a 50-byte frame has at most 50 code bytes
        chain = np.concatenate([chain, jump[chain]], axis=1)
        # once every chain has reached its end (or run past it), further steps change nothing; a frame of
        # samples has some 10 to 30 zero bytes, so look from 16 steps on
        if step >= 3 and bool((chain[:, -1] >= end).all()):
            break
        jump = jump[jump]
    ok = chain[:, -1] == end
    code_flat = np.zeros(n * (width + 2), dtype=bool)
    code_flat[chain] = True
    is_code = code_flat.reshape(n, width + 2)
    dec = np.where(is_code[:, 1:width], np.uint8(0), enc[:, 1:])
    ok &= (dec[:, 0] == PROTOCOL_MAJOR) & (dec[:, 1] == MsgType.SAMPLE) & (dec[:, 2] == 0)  # no flags
    ok &= (dec[:, 5] == 0) & (dec[:, 6] == 0)  # ack_seq 0: a block's rows carry only their frame seq
    crc_end = SAMPLE_DECODED_BYTES - CRC_SIZE
    sent = np.ascontiguousarray(dec[:, crc_end:]).view("<u4")[:, 0]
    ok &= crc32_rows(dec[:, :crc_end]) == sent
    raw = np.empty((n, SAMPLE_ROW.itemsize), dtype=np.uint8)
    raw[:, :2] = dec[:, _SEQ]
    raw[:, 2:] = dec[:, _BODY]
    return ok, raw.view(SAMPLE_ROW)[:, 0]


def encode_sample_frames(rows: Rows) -> bytes:
    """The wire bytes of one SAMPLE frame per row (frame_seq from the row, no flags, ack_seq 0), delimiters
    included: n * (SAMPLE_ENCODED_BYTES + 1) bytes, each frame what encode_frame gives for it."""
    n = len(rows)
    dec = np.zeros((n, SAMPLE_DECODED_BYTES), dtype=np.uint8)
    dec[:, 0] = PROTOCOL_MAJOR
    dec[:, 1] = MsgType.SAMPLE
    raw = np.ascontiguousarray(rows, dtype=SAMPLE_ROW).view(np.uint8).reshape(n, SAMPLE_ROW.itemsize)
    dec[:, _SEQ] = raw[:, :2]
    dec[:, _BODY] = raw[:, 2:]
    crc_end = SAMPLE_DECODED_BYTES - CRC_SIZE
    dec[:, crc_end:] = crc32_rows(dec[:, :crc_end]).astype("<u4").view(np.uint8).reshape(n, CRC_SIZE)
    # COBS: every 0x00 becomes the distance to the next 0x00 (a virtual one ends the frame), and a code byte
    # in front gives the distance to the first; frames are far below 254 bytes, so no block splits
    width = SAMPLE_DECODED_BYTES
    zero = dec == 0
    at = np.where(np.concatenate([zero, np.ones((n, 1), dtype=bool)], axis=1), np.arange(width + 1), width)
    next_zero = np.minimum.accumulate(at[:, ::-1], axis=1)[:, ::-1]  # (n, 50): the first 0x00 at or after k
    enc = np.zeros((n, SAMPLE_ENCODED_BYTES + 1), dtype=np.uint8)  # the last column: the delimiter
    enc[:, 0] = next_zero[:, 0] + 1
    enc[:, 1 : width + 1] = np.where(zero, next_zero[:, 1:] - np.arange(width), dec)
    return enc.tobytes()
