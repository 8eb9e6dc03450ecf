"""A frame-level link to a board, for checking it against PROTOCOL.md (`hilstation protocol conform`).

DeviceSession hides what a conformance check must see and do: it numbers and retries requests itself,
handshakes on open and routes stream frames away. RawLink does none of that. It sends any frame (another
version, an unknown type, a bad CRC, chosen flags and seq), keeps every frame and error it receives with
the host's monotonic time of arrival, and waits for a reply only as long as it is told.

    with RawLink.open("/dev/ttyACM0") as link:
        got = link.request(Hello(proto_major=1, proto_minor=1))    # Got(header, message, at_s) or None
"""

from __future__ import annotations

import contextlib
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import serial

from hilstation.protocol import FrameError, Message, MessageDecoder, Received, cobs, encode_message
from hilstation.protocol.crc import crc32
from hilstation.protocol.frame import Header
from hilstation.protocol.messages import FrameFlag
from hilstation.transport import PortError, open_port

POLL_S = 0.005  # how long one read waits for bytes


@dataclass(frozen=True, slots=True)
class Got:
    """A frame the board sent, decoded, with the host's monotonic time when it was read (s)."""

    header: Header
    message: Message
    at_s: float


@dataclass(frozen=True, slots=True)
class Damaged:
    """A frame that failed the receive checks (PROTOCOL.md 1.3), with its time of arrival (s)."""

    error: FrameError
    at_s: float


class RawLink:
    """Frames to and from one board; nothing automatic. Not thread-safe: one caller drives it."""

    def __init__(self, port: Any, name: str) -> None:
        self.port = port
        self.name = name
        self.decoder = MessageDecoder(mid_stream=True)
        self.frames: list[Got] = []  # every frame received, in order
        self.damaged: list[Damaged] = []
        self.seq = 0x4000  # the host's frame counter: starts anywhere (PROTOCOL.md 1.1)

    @staticmethod
    def open(url: str, *, baudrate: int = 115200) -> RawLink:
        try:
            port = open_port(url, baudrate=baudrate, timeout=POLL_S)
            port.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            raise PortError(f"cannot use {url}: {exc}") from exc
        link = RawLink(port, url)
        link.send_bytes(b"\x00")  # ends whatever the board's receiver holds (PROTOCOL.md 1)
        return link

    def __enter__(self) -> RawLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        with contextlib.suppress(serial.SerialException, OSError):
            self.port.close()

    # -- sending --------------------------------------------------------------------------------------

    def next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0xFFFF
        return self.seq

    def send_bytes(self, data: bytes) -> None:
        try:
            self.port.write(data)
        except (serial.SerialException, OSError) as exc:
            raise PortError(f"{self.name}: {exc}") from exc

    def send(
        self,
        msg: Message,
        *,
        seq: int | None = None,
        flags: int = 0,
        ack_seq: int = 0,
        version: int | None = None,
    ) -> int:
        """Sends msg in one frame; returns the seq used (the next one unless given)."""
        used = self.next_seq() if seq is None else seq
        kwargs: dict[str, Any] = {} if version is None else {"version": version}
        self.send_bytes(encode_message(msg, seq=used, ack_seq=ack_seq, flags=FrameFlag(flags), **kwargs))
        return used

    def send_body(self, body: bytes, *, crc_xor: int = 0) -> None:
        """Frames header+payload bytes as given (any version, type or length), CRC xor crc_xor (0: correct)."""
        self.send_bytes(cobs.encode(body + struct.pack("<I", crc32(body) ^ crc_xor)) + b"\x00")

    # -- receiving ------------------------------------------------------------------------------------

    def poll(self) -> int:
        """Reads what has arrived; returns how many frames (whole or damaged) it completed."""
        try:
            data = self.port.read(max(1, getattr(self.port, "in_waiting", 0) or 4096))
        except (serial.SerialException, OSError) as exc:
            raise PortError(f"{self.name}: {exc}") from exc
        if not data:
            return 0
        now = time.monotonic()
        items = self.decoder.feed(data)
        for item in items:
            if isinstance(item, Received):
                self.frames.append(Got(item.header, item.message, now))
            else:
                self.damaged.append(Damaged(item, now))
        return len(items)

    def wait_for(self, test: Callable[[Got], bool], timeout_s: float, *, since: int = 0) -> Got | None:
        """The first frame from index `since` of self.frames on that passes test, waiting up to timeout_s."""
        deadline = time.monotonic() + timeout_s
        checked = since
        while True:
            while checked < len(self.frames):
                got = self.frames[checked]
                checked += 1
                if test(got):
                    return got
            if time.monotonic() >= deadline:
                return None
            self.poll()

    def reply_to(self, seq: int, timeout_s: float, *, since: int = 0) -> Got | None:
        """The reply whose ack_seq is seq (REPLY set), or None after timeout_s."""
        return self.wait_for(lambda g: g.header.is_reply and g.header.ack_seq == seq, timeout_s, since=since)

    def request(self, msg: Message, *, timeout_s: float = 0.5, **send: Any) -> Got | None:
        """Sends msg once and waits for its reply; None when none came within timeout_s."""
        mark = len(self.frames)
        seq = self.send(msg, **send)
        return self.reply_to(seq, timeout_s, since=mark)

    def listen(self, seconds: float) -> None:
        """Reads for this long (wall time)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.poll()
