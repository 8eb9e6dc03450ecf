"""Bytes in, messages out: the frame decoder plus payload decoding (no I/O)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

from hilstation.errors import MalformedPayloadError
from hilstation.protocol.codec import decode_payload
from hilstation.protocol.frame import DecoderStats, ErrorKind, Frame, FrameDecoder, FrameError, Header
from hilstation.protocol.messages import Message, MsgType

if TYPE_CHECKING:
    from hilstation.protocol.sample_block import SampleBlock


@dataclass(frozen=True, slots=True)
class Received:
    """A decoded message with the header it came in."""

    header: Header
    message: Message


def decode_frame(frame: Frame) -> Message:
    """The message carried by a frame that passed the frame checks. Raises MalformedPayloadError."""
    return decode_payload(MsgType(frame.header.msg_type), frame.payload)


class MessageDecoder:
    """Streaming decoder from raw bytes to messages; every rejected frame is counted in `stats`."""

    def __init__(self, *, mid_stream: bool = False) -> None:
        self._frames = FrameDecoder(mid_stream=mid_stream)  # see FrameDecoder: a port opened mid-stream

    @property
    def stats(self) -> DecoderStats:
        return self._frames.stats

    def feed(self, data: bytes | bytearray | memoryview) -> list[Received | FrameError]:
        return cast(list[Received | FrameError], self._messages(self._frames.feed(data)))

    def feed_blocks(self, data: bytes | bytearray | memoryview) -> list[Received | FrameError | SampleBlock]:
        """feed, with runs of SAMPLE frames as SampleBlocks (FrameDecoder.feed_blocks): the fast path of a
        stream's reader. SampleBlock.samples() gives what feed would have given for them."""
        return self._messages(self._frames.feed_blocks(data))

    def _messages(self, items: Sequence[Frame | FrameError | SampleBlock]) -> list[Received | FrameError | SampleBlock]:
        out: list[Received | FrameError | SampleBlock] = []
        for item in items:
            if not isinstance(item, Frame):
                out.append(item)
                continue
            try:
                out.append(Received(item.header, decode_frame(item)))
            except MalformedPayloadError as exc:
                self._frames.count_malformed()
                out.append(FrameError(ErrorKind.MALFORMED, item.header, str(exc)))
        return out


def block_received(block: SampleBlock) -> Iterator[Received]:
    """A block's samples one by one, each as MessageDecoder.feed gives it."""
    for frame_seq, sample in block.samples():
        yield Received(Header(msg_type=MsgType.SAMPLE, seq=frame_seq), sample)


def each_received(items: Iterable[Received | SampleBlock]) -> Iterator[Received]:
    """Items of feed_blocks (errors aside) one message at a time, as MessageDecoder.feed gives them."""
    for item in items:
        if isinstance(item, Received):
            yield item
        else:
            yield from block_received(item)
