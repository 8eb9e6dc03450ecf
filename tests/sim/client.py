"""A minimal protocol client for driving the simulated board through its serial interface in tests.

It does what PROTOCOL.md asks of a host (one request outstanding, identical-frame retries, routing stream
frames while waiting) and keeps every stream frame it saw. The product's own DeviceSession arrives with
the capture issue; this stays small on purpose.
"""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass, field
from typing import Any

import serial

from hilstation.protocol import FrameError, Message, MessageDecoder, Received, cobs, encode_message
from hilstation.protocol.crc import crc32
from hilstation.protocol.messages import Log, Nack, Sample, Status, StatusRequest
from hilstation.transport import open_port


@dataclass
class Seen:
    samples: list[Sample] = field(default_factory=list)
    statuses: list[Status] = field(default_factory=list)
    logs: list[Log] = field(default_factory=list)
    errors: list[FrameError] = field(default_factory=list)
    unsolicited: list[Received] = field(default_factory=list)


class Client:
    def __init__(self, port: str | Any, *, timeout: float = 0.02, first_seq: int = 100) -> None:
        self.port = open_port(port, timeout=timeout) if isinstance(port, str) else port
        self.decoder = MessageDecoder()
        self.seq = first_seq
        self.seen = Seen()
        self.raw = bytearray()  # every byte received, for determinism checks
        self.keep_raw = False

    def close(self) -> None:
        self.port.close()

    def _route(self, item: Received | FrameError) -> Received | None:
        if isinstance(item, FrameError):
            self.seen.errors.append(item)
            return None
        msg = item.message
        if isinstance(msg, Sample):
            self.seen.samples.append(msg)
        elif isinstance(msg, Status) and not item.header.is_reply:
            self.seen.statuses.append(msg)
        elif isinstance(msg, Log):
            self.seen.logs.append(msg)
        elif not item.header.is_reply:
            self.seen.unsolicited.append(item)
        return item

    def poll(self, size: int = 65536) -> list[Received]:
        data = self.port.read(size)
        if self.keep_raw:
            self.raw += data
        return [r for r in (self._route(i) for i in self.decoder.feed(data)) if r is not None]

    def send_raw(self, data: bytes) -> None:
        self.port.write(data)

    def request(self, msg: Message, *, timeout_s: float = 1.0, retries: int = 3, seq: int | None = None) -> Message:
        """The reply to msg (retrying the identical frame); raises TimeoutError."""
        if seq is None:
            self.seq = (self.seq + 1) & 0xFFFF
            seq = self.seq
        frame = encode_message(msg, seq=seq)
        for _ in range(retries + 1):
            self.port.write(frame)
            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                for item in self.poll():
                    if item.header.is_reply and item.header.ack_seq == seq:
                        return item.message
        raise TimeoutError(f"no reply to {type(msg).__name__} seq {seq}")

    def expect_nack(self, msg: Message) -> Nack:
        reply = self.request(msg)
        assert isinstance(reply, Nack), reply
        return reply

    def request_raw_nack(self, body: bytes) -> Nack:
        """Send header+payload bytes framed with a correct CRC (any version/type) and wait for the NACK."""
        seq = body[3] | body[4] << 8
        self.port.write(cobs.encode(body + struct.pack("<I", crc32(body))) + b"\x00")
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            for item in self.poll():
                if isinstance(item.message, Nack) and item.header.ack_seq == seq:
                    return item.message
        raise TimeoutError("no NACK")

    def pump_samples(self, n: int, *, timeout_s: float = 30.0) -> list[Sample]:
        start = len(self.seen.samples)
        deadline = time.monotonic() + timeout_s
        while len(self.seen.samples) - start < n:
            if time.monotonic() > deadline:
                raise TimeoutError(f"only {len(self.seen.samples) - start} of {n} samples")
            self.poll()
        return self.seen.samples[start:]

    def pump_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                self.poll()
            except serial.SerialException:
                return


def _status_bracketed(c: Client) -> tuple[float, Status, float]:
    """(wall s before the request, the board's STATUS reply, wall s after it)."""
    before = time.monotonic()
    status = c.request(StatusRequest(), timeout_s=3.0)
    after = time.monotonic()
    assert isinstance(status, Status)
    return before, status, after


def pump_checking_the_clock(c: Client, seconds: float, speed: float) -> tuple[Status, Status]:
    """Pump for `seconds`, between two STATUS replies, which it returns; asserts the board's uptime between them
    is `speed` times the wall time. Each reply was made between its request and its arrival, so that uptime lies
    between speed times the wall time between the brackets' near ends and between their far ends, however late a
    busy host runs either side (the board's clock is the host's CLOCK_MONOTONIC, in this process or in a
    `hilstation sim`; 1 ms for the uptime's rounding)."""
    a1, s1, b1 = _status_bracketed(c)
    c.pump_for(seconds)
    a2, s2, b2 = _status_bracketed(c)
    up_s = (s2.uptime_ms - s1.uptime_ms) / 1000
    assert speed * (a2 - b1) - 0.002 <= up_s <= speed * (b2 - a1) + 0.002, (a1, b1, a2, b2, up_s)
    return s1, s2


def pump_checking_real_time(c: Client, seconds: float) -> None:
    """pump_checking_the_clock at speed 1 (the board's clock is the wall clock), and the board made 100 samples
    for each second of its uptime between the two replies (2 for their rounding), and streamed them."""
    s1, s2 = pump_checking_the_clock(c, seconds, speed=1)
    up_s = (s2.uptime_ms - s1.uptime_ms) / 1000
    assert abs((s2.samples_produced - s1.samples_produced) - 100 * up_s) <= 2, (s1, s2)
    assert c.seen.samples
