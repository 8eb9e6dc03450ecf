"""DeviceSession: the one way hilstation talks to a board, real or simulated.

Open by URL or path, flush, send a lone delimiter, HELLO, and ignore everything until the DEVICE_INFO
that answers it; refuse a protocol major version or parameter schema that differs, naming both sides.
One reader thread decodes everything; replies go to the request waiting for them (by ack_seq), stream
frames (SAMPLE, STATUS, LOG) go to the sink, never dropped while a request waits. Requests retry the
identical frame as PROTOCOL.md section 6.2 says.
"""

from __future__ import annotations

import contextlib
import random
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import serial

from hilstation.device.errors import (
    DeviceClaimError,
    DeviceError,
    DeviceNackError,
    DeviceTimeoutError,
    LinkLostError,
    ProtocolMismatchError,
)
from hilstation.protocol import (
    PROTOCOL_MAJOR,
    PROTOCOL_MINOR,
    SCHEMA_HASH,
    DecoderStats,
    FrameError,
    Message,
    MessageDecoder,
    Received,
    encode_message,
)
from hilstation.protocol.frame import ErrorKind
from hilstation.protocol.messages import DeviceInfo, FrameFlag, Hello, MsgType, Nack, NackReason, Sample
from hilstation.protocol.plausible import Implausible, StreamPlausibility, check_device_info
from hilstation.protocol.stream import each_received
from hilstation.transport import PortError, open_port

if TYPE_CHECKING:
    from hilstation.protocol.sample_block import SampleBlock

StreamSink = Callable[[Received], None]
# The stream items one read brought, in order (replies excepted); runs of samples come as SampleBlocks
# (protocol/sample_block.py). A consumer of a fast stream takes a read at once instead of a message at a time.
ReadSink = Callable[[list["Received | SampleBlock"]], None]
RETRIES = 3  # PROTOCOL.md 6.2: up to 3 retries, 4 attempts
# PROTOCOL.md 6.2: on a link that is damaging frames a request goes on being retried (the board's reply cache
# makes that safe), each wait half as long again; REBOOT, the one that may act twice, is never retried so
NOISY_ATTEMPTS = 16
NOISY_HANDSHAKE_FACTOR = 4  # and the handshake may take this many times its timeout
READ_CHUNK = 4096
_PORT_FAILURES = (serial.SerialException, OSError, TypeError, AttributeError)  # how a read ends when the port goes
# A quiet stream (the board's 100 Hz is 5 kB/s) is read in batches: after a read of less than
# SMALL_READ_BYTES the reader waits up to IDLE_BATCH_S for more to gather and decodes it all together,
# unless a request waits for its reply (a request wakes it) or the stream ran faster than
# QUIET_STREAM_BPS over the last RATE_WINDOW_S. About 20 reads a second instead of one or two a frame (the
# capture at 100 Hz: about 2% of a core after start-up, from 4.6%); the OS buffers kilobytes, a second of
# such a stream, so nothing is lost.
SMALL_READ_BYTES = 1024
GATHER_BYTES = 64 << 10  # a fast stream's read goes on taking what has arrived, up to this
IDLE_BATCH_S = 0.05
QUIET_STREAM_BPS = 20_000
RATE_WINDOW_S = 0.5


@dataclass
class _Waiter:
    seq: int
    event: threading.Event
    reply: Message | None = None
    device_seq: int = 0  # the frame counter of the board's reply (restarts at 0 when the board boots)


def _reads_what_is_waiting(port: Any) -> bool:
    """Whether the reader should take in_waiting bytes (posix ports, real-time sim://) or large blocks."""
    module = type(port).__module__
    if module == "serial.serialposix":
        return True
    return module.endswith("protocol_sim") and bool(port.device.options.realtime)


class DeviceSession:
    """A handshaken connection to one board. Use as a context manager, or call close()."""

    def __init__(
        self,
        port: str,
        *,
        on_stream: StreamSink | None = None,
        on_read: ReadSink | None = None,
        on_raw: Callable[[bytes], None] | None = None,
        handshake_timeout_s: float = 2.0,
        baudrate: int = 115200,
        plausibility: StreamPlausibility | None = None,
    ) -> None:
        """plausibility: the stream check to feed (a capture passes one across its reconnects, so that a jump
        over an outage is checked too); a fresh one by default."""
        self.port_name = port
        self._sink = on_stream or (lambda item: None)
        self._read_sink = on_read  # when set, on_stream is not called
        self._raw_sink = on_raw
        self._baudrate = baudrate
        self._lock = threading.Lock()  # guards the seq counter and the waiter table
        self._write_lock = threading.Lock()
        self._waiters: dict[int, _Waiter] = {}
        self._seq = random.randrange(1, 0xFFFF)  # a fresh process must not reuse the last one's seqs
        self._stop = threading.Event()
        self._wake = threading.Event()  # a request is waiting: the reader stops batching
        self._quiet = True  # the stream was slower than QUIET_STREAM_BPS in the last window
        self._window_start = time.monotonic()
        self._window_bytes = 0
        self._lost: BaseException | None = None
        # every sample the sinks get is checked (protocol/plausible.py), those of a stream already running before
        # the handshake too (they are a capture's after a reconnect); the reader thread feeds it
        self._plausibility = plausibility or StreamPlausibility()
        self.last_reply_seq: int | None = None  # the board's frame seq of the last reply a request received
        # the board may be sending already (a stream another program left running): the first bytes can be
        # the tail of a frame, which is not a link error
        self.decoder = MessageDecoder(mid_stream=True)
        self.info: DeviceInfo
        self._serial: Any = open_port(port, baudrate=baudrate, timeout=0.05)
        self._read_waiting = _reads_what_is_waiting(self._serial)
        self._flush_input()  # before the reader starts: bytes left from before this open are not this session's
        self._reader = threading.Thread(target=self._read_loop, name=f"hilstation-reader {port}", daemon=True)
        self._reader.start()
        try:
            self.info = self._handshake(handshake_timeout_s)
        except BaseException:
            self.close()
            raise

    # -- lifecycle ----------------------------------------------------------------------------------

    def __enter__(self) -> DeviceSession:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        self._wake.set()
        if self._reader.is_alive() and self._reader is not threading.current_thread():
            self._reader.join(timeout=2.0)
        with contextlib.suppress(serial.SerialException, OSError):
            self._serial.close()

    @property
    def alive(self) -> bool:
        return self._lost is None and not self._stop.is_set()

    @property
    def lost(self) -> BaseException | None:
        """Why the session stopped being usable while open (the port failed, the board's stream was refused as
        a fault), or None: what a UI says when the next action finds it dead."""
        return self._lost

    @property
    def stats(self) -> DecoderStats:
        return self.decoder.stats

    # -- handshake ----------------------------------------------------------------------------------

    def _flush_input(self) -> None:
        try:
            self._serial.reset_input_buffer()
        except (serial.SerialException, OSError) as exc:
            self._serial.close()
            raise PortError(f"cannot use {self.port_name}: {exc}") from exc

    def _handshake(self, timeout_s: float) -> DeviceInfo:
        self._write(b"\x00")  # ends whatever garbage the board's receiver holds
        start = time.monotonic()
        per_try = max(0.2, timeout_s / (RETRIES + 1))
        damaged_before, frames_before = self._damaged(), self.decoder.stats.frames_ok
        while True:
            try:
                reply = self.request(
                    Hello(proto_major=PROTOCOL_MAJOR, proto_minor=PROTOCOL_MINOR), timeout_s=per_try, retries=0
                )
            except DeviceTimeoutError:
                noisy = self._damaged() > damaged_before  # a board is there, behind a link that damages frames
                limit = timeout_s * (NOISY_HANDSHAKE_FACTOR if noisy else 1)
                if time.monotonic() - start >= limit:
                    if noisy:
                        tried = f"within {limit:g} s, attempts of {per_try:g} s or more"
                        raise DeviceTimeoutError(
                            self._no_reply("HELLO", tried, damaged_before, frames_before)
                        ) from None
                    raise DeviceTimeoutError(
                        f"no answer to HELLO from {self.port_name} within {timeout_s:g} s "
                        "(is it a hilstation board, at the right baud rate, and not held by another program?)"
                    ) from None
                continue
            break
        if not isinstance(reply, DeviceInfo):
            raise ProtocolMismatchError(f"{self.port_name} answered HELLO with {type(reply).__name__}, not DEVICE_INFO")
        if reply.proto_major != PROTOCOL_MAJOR:
            raise ProtocolMismatchError(
                f"{self.port_name} speaks protocol {reply.proto_major}.{reply.proto_minor}, "
                f"this hilstation speaks {PROTOCOL_MAJOR}.{PROTOCOL_MINOR}: update one of them"
            )
        if reply.schema_hash != SCHEMA_HASH:
            raise ProtocolMismatchError(
                f"{self.port_name} has parameter schema 0x{reply.schema_hash:08X}, this hilstation has "
                f"0x{SCHEMA_HASH:08X}: the firmware and hilstation were built from different params.toml"
            )
        found = check_device_info(reply)
        if found is not None:
            raise DeviceClaimError(f"{self.port_name}: {found.message}", found.field, found.value, in_stream=False)
        self._plausibility.claimed(reply)
        return reply

    def _damaged(self) -> int:
        s = self.decoder.stats
        return s.crc + s.framing + s.oversize + s.bad_version + s.malformed

    def _no_reply(self, request: str, tried: str, damaged_before: int, frames_before: int) -> str:
        """The timeout line: which request, how long it was tried, and how many frames the link damaged."""
        line = f"{self.port_name}: no reply to {request} {tried}"
        damaged = self._damaged() - damaged_before
        if damaged == 0:
            return line
        whole = self.decoder.stats.frames_ok - frames_before
        return (
            f"{line}; the link damaged {damaged} of {damaged + whole} frames meanwhile: too noisy to use "
            "(check the cable, the baud rate and the ground)"
        )

    def rehandshake(self, timeout_s: float = 5.0) -> DeviceInfo:
        """Handshake again on the open port (after a REBOOT: the board's USB bridge keeps the port)."""
        self.info = self._handshake(timeout_s)
        return self.info

    # -- requests -----------------------------------------------------------------------------------

    def _next_seq(self) -> int:
        with self._lock:
            self._seq = (self._seq + 1) & 0xFFFF
            return self._seq

    def _write(self, data: bytes) -> None:
        try:
            with self._write_lock:
                self._serial.write(data)
        except (serial.SerialException, OSError) as exc:
            self._lost = exc
            raise LinkLostError(f"{self.port_name}: {exc}") from exc

    def request(self, msg: Message, *, timeout_s: float | None = None, retries: int = RETRIES) -> Message:
        """Send a request and return its reply; retries the identical frame on timeout.

        Raises DeviceTimeoutError after the last attempt, DeviceNackError when the board refuses the frame,
        LinkLostError when the port fails.
        """
        if isinstance(self._lost, DeviceError):
            raise self._lost  # the board's own fault (a stream fault, another protocol): as it was said
        if self._lost is not None:
            raise LinkLostError(f"{self.port_name}: the link is down ({self._lost})")
        timeout = (msg.TIMEOUT_MS / 1000.0 if msg.TIMEOUT_MS else 0.2) if timeout_s is None else timeout_s
        seq = self._next_seq()
        waiter = _Waiter(seq, threading.Event())
        with self._lock:
            self._waiters[seq] = waiter
        self._wake.set()
        damaged_before, frames_before = self._damaged(), self.decoder.stats.frames_ok
        try:
            attempt, wait = 0, timeout
            while True:
                flags = FrameFlag.RETRY if attempt else FrameFlag(0)
                # a retry is the identical request: same seq and payload (the RETRY flag is informational)
                self._write(encode_message(msg, seq=seq, flags=flags))
                if waiter.event.wait(wait):
                    if waiter.reply is None:  # woken because the link ended, not by a reply
                        self.raise_if_lost()
                        raise LinkLostError(f"{self.port_name}: the link ended during {msg.TYPE.name}")
                    break
                if self._lost is not None:
                    raise LinkLostError(f"{self.port_name}: {self._lost}")
                attempt += 1
                damaged = self._damaged() - damaged_before
                noisy = damaged > 0 and msg.TYPE != MsgType.REBOOT and retries == RETRIES
                if attempt > retries and not (noisy and attempt < NOISY_ATTEMPTS):
                    break
                if attempt > retries:
                    wait = min(wait * 1.5, 1.0)  # back off: a burst of noise may pass
            if not waiter.event.is_set():
                tried = f"after {attempt} attempts of {timeout:g} s or more"
                raise DeviceTimeoutError(self._no_reply(msg.TYPE.name, tried, damaged_before, frames_before))
        finally:
            with self._lock:
                self._waiters.pop(seq, None)
        reply = waiter.reply
        if reply is None:  # woken because the link ended, as the last attempt timed out
            self.raise_if_lost()
            raise LinkLostError(f"{self.port_name}: the link ended during {msg.TYPE.name}")
        self.last_reply_seq = waiter.device_seq
        if isinstance(reply, Nack):
            raise DeviceNackError(msg.TYPE.name, NackReason(reply.reason), reply.detail)
        return reply

    # -- the reader thread --------------------------------------------------------------------------

    def _read_once(self) -> bytes:
        """What the port has now (waiting up to its timeout for the first byte).

        On a posix serial port or pty, read(n) collects bytes over several selects and, when the port then
        fails (a USB unplug), raises and throws away everything it had collected: up to a timeout's worth of
        samples. Reading only what is waiting loses nothing that arrived, and hands a reply on as soon as it
        is in: read(n) would hold it until n bytes or the timeout (50 ms a request on a quiet real-time
        sim://). Other ports (socket://, whose in_waiting is 0 or 1, and sim:// at speed=max, whose read
        returns one step of simulated time) are read in large blocks.
        """
        if self._read_waiting:
            waiting = self._serial.in_waiting
            data = bytes(self._serial.read(waiting if waiting else 1))
            # a fast stream: take what has arrived meanwhile too (a pty holds 4 KiB), so that a read is decoded
            # in one pass of many frames; each read returns only what is already there
            while SMALL_READ_BYTES <= len(data) < GATHER_BYTES:
                more = self._read_arrived()
                if not more:
                    break
                data += more
            return data
        return bytes(self._serial.read(READ_CHUNK))

    def _read_arrived(self) -> bytes:
        """What has arrived and waits in the port's buffer, without waiting for more (posix ports)."""
        waiting = self._serial.in_waiting
        return bytes(self._serial.read(waiting)) if waiting else b""

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._read_once()
            except _PORT_FAILURES as exc:
                self._fail(exc)
                return
            if data and self._read_waiting and self._batching(len(data)):
                # a quiet stream: let it gather and decode it together (a request or close() ends the wait)
                self._wake.wait(IDLE_BATCH_S)
                try:
                    data += self._read_arrived()
                except _PORT_FAILURES as exc:
                    self._take(data)  # what was read before the port failed is kept
                    self._fail(exc)
                    return
            self._wake.clear()
            if data:
                self._take(data)

    def _fail(self, exc: BaseException) -> None:
        if not self._stop.is_set():
            self._lost = exc
            self._wake_all()

    def _batching(self, n_read: int) -> bool:
        """Whether to let a quiet stream gather before the next read."""
        now = time.monotonic()
        self._window_bytes += n_read
        if now - self._window_start >= RATE_WINDOW_S:
            self._quiet = self._window_bytes / (now - self._window_start) < QUIET_STREAM_BPS
            self._window_start, self._window_bytes = now, 0
        return self._quiet and n_read < SMALL_READ_BYTES and not self._waiters

    def _take(self, data: bytes) -> None:
        """Decode what was read and route it: replies to their requests, the rest to the sinks."""
        if self._raw_sink is not None:
            self._raw_sink(data)
        stream: list[Received | SampleBlock] = []
        for item in self.decoder.feed_blocks(data):
            if isinstance(item, FrameError):
                if item.kind is ErrorKind.BAD_VERSION and item.header is not None:
                    self._route_version_error(item.header.version)
            elif not (isinstance(item, Received) and self._route_reply(item)):
                stream.append(item)  # a message of the stream, or a SampleBlock
        if not stream:
            return
        stream = self._plausible(stream)
        if not stream:
            return
        if self._read_sink is not None:
            self._read_sink(stream)
            return
        for got in each_received(stream):
            self._sink(got)

    def _plausible(self, stream: list[Received | SampleBlock]) -> list[Received | SampleBlock]:
        """The stream items up to the first sample no honest board sends; at that one the session ends with a
        DeviceClaimError (what came before it is delivered: nothing received in good faith is lost)."""
        if isinstance(self._lost, DeviceClaimError):
            return []  # after a stream fault nothing the board sends is believed
        check = self._plausibility
        for i, item in enumerate(stream):
            if not isinstance(item, Received):  # a SampleBlock (not imported: numpy only when samples come)
                rows = item.rows
                cut = check.add_rows(rows["sample_seq"], rows["device_time_us"], rows["param_generation"])
                if cut is not None:
                    j, found = cut
                    self._stream_fault(found)
                    return [*stream[:i], type(item)(rows[:j])] if j else stream[:i]
            elif isinstance(item.message, Sample):
                s = item.message
                found_one = check.add(s.sample_seq, s.device_time_us, s.param_generation)
                if found_one is not None:
                    self._stream_fault(found_one)
                    return stream[:i]
        return stream

    def _stream_fault(self, found: Implausible) -> None:
        self._lost = DeviceClaimError(f"{self.port_name}: {found.message}", found.field, found.value, in_stream=True)
        self._wake_all()

    def _route_reply(self, item: Received) -> bool:
        """A reply goes to the request waiting for it; True if item was a reply."""
        if not item.header.is_reply:
            return False
        with self._lock:
            waiter = self._waiters.get(item.header.ack_seq)
        if waiter is not None and not waiter.event.is_set():
            waiter.reply = item.message
            waiter.device_seq = item.header.seq
            waiter.event.set()
        return True  # a late duplicate reply to a retried request: already answered

    def _route_version_error(self, version: int) -> None:
        # A board of another major version answers in its own version: say so instead of timing out.
        self._lost = ProtocolMismatchError(
            f"{self.port_name} speaks protocol major version {version}, "
            f"this hilstation speaks {PROTOCOL_MAJOR}: update one of them"
        )
        self._wake_all()

    def _wake_all(self) -> None:
        with self._lock:
            for waiter in self._waiters.values():
                waiter.event.set()

    def mark_lost(self, why: BaseException) -> None:
        """The caller decided the board is gone (it stopped answering on a port that is still open)."""
        if self._lost is None:
            self._lost = why
        self._wake_all()

    def raise_if_lost(self) -> None:
        """Raise the error that ended the link, if it ended."""
        if isinstance(self._lost, DeviceError):
            raise self._lost
        if self._lost is not None:
            raise LinkLostError(f"{self.port_name}: {self._lost}")
