"""Frames: header + payload + CRC-32, COBS-encoded and 0x00-delimited; a streaming decoder (no I/O).

Decoded frame: version u8 | msg_type u8 | flags u8 | seq u16 | ack_seq u16 | payload | crc32 u32,
little-endian, the CRC over everything before it. At most MAX_FRAME (254) decoded bytes.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, cast

from hilstation.errors import ProtocolError
from hilstation.protocol import cobs
from hilstation.protocol.codec import encode_payload
from hilstation.protocol.crc import crc32
from hilstation.protocol.messages import (
    CRC_SIZE,
    HEADER_SIZE,
    MAX_ENCODED,
    MAX_FRAME,
    MAX_PAYLOAD,
    PROTOCOL_MAJOR,
    FrameFlag,
    Message,
    MsgType,
)

if TYPE_CHECKING:  # numpy is imported with the first run of samples, not by every command
    import numpy as np
    import numpy.typing as npt

    from hilstation.protocol.sample_block import SampleBlock

# A SAMPLE frame of the current layout on the wire: header, the 38-byte payload, CRC, one COBS code byte
# (protocol/sample_block.py decodes runs of them at once)
SAMPLE_ENCODED_BYTES = HEADER_SIZE + 38 + CRC_SIZE + 1
MIN_BLOCK = 16  # fewer go frame by frame: numpy's per-call cost would exceed the Python path's

_HEADER = struct.Struct("<BBBHH")
_CRC = struct.Struct("<I")
_KNOWN_TYPES = frozenset(int(t) for t in MsgType)
DELIMITER = b"\x00"
NO_FLAGS = FrameFlag(0)


@dataclass(frozen=True, slots=True)
class Header:
    """A frame header. `seq` counts the sender's frames; `ack_seq` is the seq of the request answered."""

    msg_type: int
    seq: int
    ack_seq: int = 0
    flags: FrameFlag = NO_FLAGS
    version: int = PROTOCOL_MAJOR

    @property
    def is_reply(self) -> bool:
        return bool(self.flags & FrameFlag.REPLY)


def encode_frame(header: Header, payload: bytes) -> bytes:
    """The wire bytes of one frame: COBS(header + payload + CRC) followed by the 0x00 delimiter."""
    return encode_frame_fields(
        header.msg_type, header.seq, header.ack_seq, int(header.flags), payload, version=header.version
    )


def encode_frame_fields(
    msg_type: int, seq: int, ack_seq: int, flags: int, payload: bytes, *, version: int = PROTOCOL_MAJOR
) -> bytes:
    """encode_frame without building a Header (the per-sample path of a 100 Hz stream)."""
    if len(payload) > MAX_PAYLOAD:
        raise ProtocolError(f"payload of {len(payload)} bytes exceeds the maximum of {MAX_PAYLOAD}")
    try:
        body = _HEADER.pack(version, msg_type, flags, seq, ack_seq) + payload
    except struct.error as exc:
        raise ProtocolError(
            f"header field out of range: version={version} type={msg_type} flags={flags} seq={seq} ack_seq={ack_seq}"
        ) from exc
    return cobs.encode(body + _CRC.pack(crc32(body))) + DELIMITER


def encode_message(
    msg: Message,
    *,
    seq: int,
    ack_seq: int = 0,
    flags: FrameFlag = NO_FLAGS,
    version: int = PROTOCOL_MAJOR,
) -> bytes:
    """The wire bytes of `msg` in one frame."""
    header = Header(msg_type=msg.TYPE, seq=seq, ack_seq=ack_seq, flags=flags, version=version)
    return encode_frame(header, encode_payload(msg))


class ErrorKind(enum.Enum):
    """Why a delimited frame was not accepted."""

    FRAMING = "framing"  # invalid COBS, or shorter than header + CRC
    CRC = "crc"
    OVERSIZE = "oversize"  # more than MAX_ENCODED bytes before a delimiter
    BAD_VERSION = "bad_version"  # CRC fine, major version unknown
    UNKNOWN_TYPE = "unknown_type"  # CRC and version fine, message type unknown
    MALFORMED = "malformed"  # known type, payload not decodable (counted by the message layer)


@dataclass(frozen=True, slots=True)
class Frame:
    """A frame that passed framing, CRC, version and type checks."""

    header: Header
    payload: bytes


@dataclass(frozen=True, slots=True)
class FrameError:
    """A rejected frame; `header` is set when the CRC was valid (BAD_VERSION, UNKNOWN_TYPE, MALFORMED)."""

    kind: ErrorKind
    header: Header | None = None
    detail: str = ""


@dataclass(frozen=True, slots=True)
class DecoderStats:
    """Counters since the decoder was created."""

    bytes_in: int = 0
    frames_ok: int = 0
    framing: int = 0
    crc: int = 0
    oversize: int = 0
    bad_version: int = 0
    unknown_type: int = 0
    malformed: int = 0
    # Bytes before the first delimiter of a decoder that started listening mid-stream (a port opened while
    # the board was sending) that did not form a frame: the tail of a frame sent before anyone listened.
    # Not a link error: nothing was damaged on the wire.
    lead_in_bytes: int = 0

    @property
    def errors(self) -> int:
        return self.framing + self.crc + self.oversize + self.bad_version + self.unknown_type + self.malformed


_STAT_FIELDS = tuple(f.name for f in fields(DecoderStats))


class FrameDecoder:
    """Streaming frame decoder: feed bytes in pieces of any size, get frames and errors back.

    Memory is bounded by MAX_ENCODED: a run longer than that without a delimiter is counted once as
    OVERSIZE and skipped up to the next delimiter. Consecutive delimiters are idle line, not errors.

    mid_stream: the decoder starts listening to a link that may already be sending (a port just opened).
    What comes before the first delimiter is then either a whole frame (accepted as usual) or the tail of
    one whose start was never seen: that is counted in `lead_in_bytes`, not as an error, and not returned.
    """

    def __init__(self, *, mid_stream: bool = False) -> None:
        self._buf = bytearray()
        self._skipping = False
        self._counts = dict.fromkeys(_STAT_FIELDS, 0)
        self._lead_in = mid_stream  # until the first delimiter

    @property
    def stats(self) -> DecoderStats:
        return DecoderStats(**self._counts)

    @property
    def pending(self) -> int:
        """Bytes held waiting for a delimiter."""
        return len(self._buf)

    def count_malformed(self) -> None:
        """Called by the message layer when a frame's payload does not decode."""
        self._counts["malformed"] += 1

    def feed(self, data: bytes | bytearray | memoryview) -> list[Frame | FrameError]:
        """Decode everything complete in data (plus what earlier calls left pending)."""
        return cast(list[Frame | FrameError], self._feed(data, blocks=False))

    def feed_blocks(self, data: bytes | bytearray | memoryview) -> list[Frame | FrameError | SampleBlock]:
        """feed, with runs of SAMPLE frames decoded at once as SampleBlocks (their payloads decoded too).

        The same frames, errors and counts as feed; only the form of accepted SAMPLE frames differs."""
        return self._feed(data, blocks=True)

    def _feed(self, data: bytes | bytearray | memoryview, *, blocks: bool) -> list[Frame | FrameError | SampleBlock]:
        chunk = bytes(data)
        self._counts["bytes_in"] += len(chunk)
        out: list[Frame | FrameError | SampleBlock] = []
        pieces = chunk.split(DELIMITER)
        if len(pieces) > 1 and not (self._buf or self._lead_in or self._skipping):
            whole = pieces[:-1]  # the chunk starts a frame: every piece before its last delimiter is whole
        else:
            self._accumulate(pieces[0], out)
            if len(pieces) == 1:
                return out
            self._delimiter(out)
            whole = pieces[1:-1]
        # between two delimiters: whole frames, with nothing pending or skipped before them
        if blocks:
            self._whole_frames_in_blocks(whole, out)
        else:
            for piece in whole:
                self._whole_frame(piece, out)
        self._accumulate(pieces[-1], out)
        return out

    def _delimiter(self, out: list[Frame | FrameError | SampleBlock]) -> None:
        if self._lead_in:
            self._end_lead_in(out)
        elif self._skipping:
            self._skipping = False
        elif self._buf:
            out.append(self._finish(bytes(self._buf)))
        self._buf.clear()

    def _whole_frame(self, piece: bytes, out: list[Frame | FrameError | SampleBlock]) -> None:
        if not piece:
            return  # idle line
        if len(piece) > MAX_ENCODED:
            self._counts["oversize"] += 1
            out.append(FrameError(ErrorKind.OVERSIZE, detail=f"more than {MAX_ENCODED} bytes without a delimiter"))
            return
        out.append(self._finish(piece))

    def _whole_frames_in_blocks(self, pieces: list[bytes], out: list[Frame | FrameError | SampleBlock]) -> None:
        """Every piece of a SAMPLE frame's length is decoded in one pass (numpy's cost is per call, so one
        call a read, whatever the STATUS and reply frames between them); runs of accepted ones become
        SampleBlocks, and every other piece goes through _finish in its place."""
        candidates = [i for i, piece in enumerate(pieces) if len(piece) == SAMPLE_ENCODED_BYTES]
        if len(candidates) < MIN_BLOCK:
            for piece in pieces:
                self._whole_frame(piece, out)
            return
        from hilstation.protocol.sample_block import decode_sample_frames  # noqa: PLC0415 (numpy: see above)

        ok, rows = decode_sample_frames(b"".join([pieces[i] for i in candidates]), len(candidates))
        row_of = {i: r for r, (i, good) in enumerate(zip(candidates, ok.tolist(), strict=True)) if good}
        start = end = -1  # the rows of the block being gathered
        for i, piece in enumerate(pieces):
            r = row_of.get(i)
            if r is not None:  # accepted pieces next to each other are next to each other in rows
                start, end = (r if start < 0 else start), r + 1
                continue
            if start >= 0:
                self._emit_block(rows[start:end], out)
                start = -1
            self._whole_frame(piece, out)  # a rejected candidate is judged and counted frame by frame
        if start >= 0:
            self._emit_block(rows[start:end], out)

    def _emit_block(self, rows: npt.NDArray[np.void], out: list[Frame | FrameError | SampleBlock]) -> None:
        from hilstation.protocol.sample_block import SampleBlock  # noqa: PLC0415 (numpy: see above)

        out.append(SampleBlock(rows))
        self._counts["frames_ok"] += len(rows)

    def _end_lead_in(self, out: list[Frame | FrameError | SampleBlock]) -> None:
        """The first delimiter after a mid-stream start: a whole frame before it counts, a tail does not."""
        self._lead_in = False
        if self._skipping:
            self._skipping = False
            return
        if not self._buf:
            return
        saved = dict(self._counts)
        item = self._finish(bytes(self._buf))
        if isinstance(item, Frame):
            out.append(item)
            return
        self._counts = saved  # the rejection was the lead-in's, not the link's
        self._counts["lead_in_bytes"] += len(self._buf)

    def _accumulate(self, piece: bytes, out: list[Frame | FrameError | SampleBlock]) -> None:
        if self._skipping and self._lead_in:
            self._counts["lead_in_bytes"] += len(piece)
        if self._skipping or not piece:
            return
        self._buf += piece
        if self._lead_in and len(self._buf) > MAX_ENCODED:
            self._counts["lead_in_bytes"] += len(self._buf)
            self._buf.clear()
            self._skipping = True
            return
        if len(self._buf) > MAX_ENCODED:
            self._buf.clear()
            self._skipping = True
            self._counts["oversize"] += 1
            out.append(FrameError(ErrorKind.OVERSIZE, detail=f"more than {MAX_ENCODED} bytes without a delimiter"))

    def _finish(self, encoded: bytes) -> Frame | FrameError:
        try:
            frame = cobs.decode(encoded)
        except cobs.CobsError as exc:
            return self._error(ErrorKind.FRAMING, None, str(exc))
        if len(frame) < HEADER_SIZE + CRC_SIZE:
            return self._error(ErrorKind.FRAMING, None, f"frame of {len(frame)} bytes is shorter than header + CRC")
        if len(frame) > MAX_FRAME:  # unreachable with MAX_ENCODED = MAX_FRAME + 1, kept as a guard
            return self._error(ErrorKind.OVERSIZE, None, f"frame of {len(frame)} bytes")
        (sent_crc,) = _CRC.unpack_from(frame, len(frame) - CRC_SIZE)
        body = frame[:-CRC_SIZE]
        if crc32(body) != sent_crc:
            return self._error(ErrorKind.CRC, None, f"CRC 0x{sent_crc:08X} does not match 0x{crc32(body):08X}")
        version, msg_type, flags, seq, ack_seq = _HEADER.unpack_from(body)
        header = Header(msg_type=msg_type, seq=seq, ack_seq=ack_seq, flags=FrameFlag(flags), version=version)
        if version != PROTOCOL_MAJOR:
            return self._error(
                ErrorKind.BAD_VERSION, header, f"major version {version}, this side speaks {PROTOCOL_MAJOR}"
            )
        if msg_type not in _KNOWN_TYPES:
            return self._error(ErrorKind.UNKNOWN_TYPE, header, f"message type 0x{msg_type:02X}")
        self._counts["frames_ok"] += 1
        return Frame(header, body[HEADER_SIZE:])

    def _error(self, kind: ErrorKind, header: Header | None, detail: str) -> FrameError:
        self._counts[kind.value] += 1
        return FrameError(kind, header, detail)
