"""The capture loop: a board's stream into a capture file, through unplugs, noise and Ctrl-C.

The reader thread of the session puts every stream frame in a queue; this loop, in the caller's
thread, writes them, counts loss exactly from the sequence numbers, flushes every second and
reconnects when the link drops (same board, checked by its unique id), recording each outage as an
event in the same file. A board that stops streaming while its link stays up (its MCU was reset by a
watchdog or a brown-out and wants a new HELLO) is asked what happened and its stream restarted.
"""

from __future__ import annotations

import contextlib
import math
import queue
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hilstation.capture.header import capture_record, device_record, host_record, parameter_record
from hilstation.capture.loss import SequenceTracker
from hilstation.capture.outage import Outage
from hilstation.device import DeviceClaimError, DeviceError, DeviceSession, LinkLostError
from hilstation.device.errors import DeviceNackError
from hilstation.log import layout
from hilstation.log.capture_events import (
    CaptureStart,
    CaptureStop,
    DeviceFault,
    DeviceRestart,
    Gap,
    GaveUp,
    KnownEvent,
    OutageEnd,
    OutageStart,
    ParamChange,
    StreamRestarted,
    ThermalRange,
    WrongBoard,
    event_json,
)
from hilstation.log.schemas import FOXGLOVE_LOG_TOPIC, foxglove_log
from hilstation.log.writer import CaptureWriter
from hilstation.protocol import Received
from hilstation.protocol.messages import (
    Log,
    NackReason,
    Sample,
    SampleFlag,
    Status,
    StatusFlag,
    StatusRequest,
    StreamMask,
    StreamStart,
    StreamStop,
)
from hilstation.protocol.plausible import StreamPlausibility
from hilstation.protocol.sample_block import SampleBlock
from hilstation.protocol.stream import each_received
from hilstation.transport import PortError
from hilstation.transport.usb import UsbIdentity, find_again, identity_of

RECONNECT_POLL_S = 0.25
LOOP_WAIT_S = 0.1  # the loop looks at the clock (flush, progress, a stop asked for) at least this often
STREAMS = int(StreamMask.SAMPLE | StreamMask.STATUS)  # what a capture records: the samples and the 1 Hz status


class CaptureEnd(StrEnum):
    """Why a capture ended, as its file's summary and the CLI's last line say it."""

    COMPLETE = "complete"  # the run's device time is all there (samples or counted losses)
    INTERRUPTED = "interrupted"  # cancelled (Ctrl-C, SIGTERM, the TUI): the file is complete up to then
    DEVICE_LOST = "device lost"  # the board did not come back within reconnect_timeout_s
    OUTAGE_PAST_END = "outage past the end"  # the board came back after the run's end: its tail is lost
    # the board claimed or streamed what it cannot mean (protocol/plausible.py): the file holds the run up to it
    DEVICE_FAULT = "device fault"


STALL_S = 2.0  # no sample for this long (wall time) while the link is up: ask the board what happened
STALL_PERIODS = 20  # ... or this many sample periods, for a board set to a slow rate
THERMAL_BACK_S = 1.0  # back inside the thermal calibration's range this long before it counts as back


# The reader thread decodes and this loop writes, both mostly in numpy calls, each of which lets go of
# the GIL and must then wait for it: at Python's 5 ms switch interval the two threads convoy, each waiting
# out the other's slice (a pty capture's wall time is a third shorter at 0.5 ms). Set for the run, then restored.
GIL_SWITCH_INTERVAL_S = 0.0005


@contextlib.contextmanager
def _quick_gil_handover() -> Iterator[None]:
    before = sys.getswitchinterval()
    sys.setswitchinterval(min(before, GIL_SWITCH_INTERVAL_S))
    try:
        yield
    finally:
        sys.setswitchinterval(before)


@dataclass(frozen=True)
class CaptureOptions:
    port: str
    out: Path
    duration_s: float  # of device time: an accelerated simulated hour takes seconds
    label: str = ""
    notes: str = ""
    raw_frames: bool = False
    overwrite: bool = False
    reconnect_timeout_s: float = 60.0
    device_clock: bool = False  # MCAP log_time on the device's clock (docs/log-format.md), not the receive time


@dataclass
class Progress:
    """What the progress display shows; updated in place by the recorder."""

    device_s: float = 0.0
    duration_s: float = 0.0
    samples: int = 0
    lost: int = 0
    link_errors: int = 0
    outages: int = 0
    rate_hz: float = 0.0
    wall_s: float = 0.0
    connected: bool = True


@dataclass
class CaptureResult:
    path: Path
    reason: CaptureEnd
    samples: int
    lost: int
    gaps: int
    outages: list[Outage] = field(default_factory=list)
    restarts: int = 0
    duplicates: int = 0
    link_errors: int = 0
    device_s: float = 0.0
    wall_s: float = 0.0
    device_dropped: int | None = None  # STATUS samples_dropped at the end (the board's own count)
    lost_at_end: int = 0  # of `lost`: the run's last samples, never received (an outage past the end)
    fault: str = ""  # DEVICE_FAULT: the one line saying what the board claimed or streamed
    out_of_cal: int = 0  # samples the board flagged THERMAL_CLIPPED (outside its thermal calibration)


class Recorder:
    """Runs one capture. `progress` is called about four times a second from the calling thread."""

    def __init__(
        self,
        options: CaptureOptions,
        progress: Callable[[Progress], None] | None = None,
        should_stop: Callable[[], bool] = lambda: False,
        tap: Callable[[Received], None] | None = None,
    ) -> None:
        self.options = options
        self._tap = tap  # a watcher of the stream (a live view), called on the reader thread
        self._should_stop = should_stop  # checked between records: Ctrl-C never tears a record
        self._progress_cb = progress or (lambda p: None)
        # what the reader thread got, a read at a time (stream items, or raw bytes with raw_frames)
        self._queue: queue.SimpleQueue[tuple[int, list[Received | SampleBlock] | bytes]] = queue.SimpleQueue()
        self.tracker = SequenceTracker()
        self.progress = Progress(duration_s=options.duration_s)
        self._outages: list[Outage] = []
        # run time of a sample = its device time - _origin_us; a new boot moves the origin (integer us: exact)
        self._origin_us: int | None = None
        self._run_us = 0  # run time of the last sample kept
        self._clock_anchor_ns: int | None = None  # device_clock: the log time of run time 0
        self._last_log_ns: int | None = None  # device_clock: the last sample's log time
        self._period_us = 0
        self._last_status: Status | None = None
        self._generation: int | None = None
        self._mark_next = 0  # host_flags for the next sample
        self._link_errors_before = 0  # decoder errors of sessions that ended
        self._done = False
        self._tail_after_outage = False  # the run's end fell in an outage (_count_tail)
        self._lost_at_end = 0
        self._out_of_cal = 0  # samples flagged THERMAL_CLIPPED: outside the thermal calibration's range
        self._outside_cal = False  # the board is outside the range (since the last thermal_range event)
        self._inside_since: tuple[int, int, int] | None = None  # back inside at (seq, temp_raw), for this many
        self._last_sample_wall = time.monotonic()
        # one stream check across the reconnects: a jump of sample_seq over an outage is checked too
        self._plausibility = StreamPlausibility()
        self._fault: DeviceClaimError | None = None

    # -- sinks (reader thread) ----------------------------------------------------------------------

    def _on_read(self, items: list[Received | SampleBlock]) -> None:
        self._queue.put((time.time_ns(), items))
        if self._tap is not None:
            for item in each_received(items):
                self._tap(item)

    def _on_raw(self, data: bytes) -> None:
        self._queue.put((time.time_ns(), data))

    def _connect(self, port: str) -> DeviceSession:
        return DeviceSession(
            port,
            on_read=self._on_read,
            on_raw=self._on_raw if self.options.raw_frames else None,
            plausibility=self._plausibility,
        )

    # -- main ---------------------------------------------------------------------------------------

    def run(self) -> CaptureResult:
        with _quick_gil_handover():
            return self._run()

    def _run(self) -> CaptureResult:
        opts = self.options
        started = time.monotonic()
        identity = identity_of(opts.port)
        session = self._connect(opts.port)
        uid = session.info.device_uid
        self._period_us = session.info.sample_period_us
        try:
            writer = CaptureWriter(opts.out, raw_frames=opts.raw_frames, overwrite=opts.overwrite)
        except BaseException:
            session.close()
            raise
        reason = CaptureEnd.COMPLETE
        self.session = session
        try:
            self._write_header(writer, session, identity)
            session.request(StreamStart(streams=STREAMS))
            reason = self._loop(writer, uid, identity, started)
        except KeyboardInterrupt:
            reason = CaptureEnd.INTERRUPTED
        except DeviceClaimError as exc:
            reason, self._fault = CaptureEnd.DEVICE_FAULT, exc
        except BaseException:
            reason = CaptureEnd.INTERRUPTED  # stopped by an error (a caller's callback, the disk): never "complete"
            raise
        finally:
            with contextlib.suppress(DeviceError, PortError):  # the board may be gone; the file matters now
                self.session.request(StreamStop(streams=STREAMS), retries=1)
            self.session.close()
            if not writer.failed:
                self._drain(writer)  # what came before the fault is kept
                if self._fault is not None:
                    self._event(writer, DeviceFault(time.time_ns(), self._fault.field, str(self._fault)))
            self._finish(writer, reason, time.monotonic() - started)
        return self._result(reason, time.monotonic() - started, self.session)

    def _write_header(self, writer: CaptureWriter, session: DeviceSession, identity: UsbIdentity | None) -> None:
        o = self.options
        writer.metadata(layout.META_CAPTURE, capture_record(o, identity))
        writer.metadata(layout.META_DEVICE, device_record(session.info))
        writer.metadata(layout.META_PARAMETERS, parameter_record(session))
        writer.metadata(layout.META_HOST, host_record())
        self._event(writer, CaptureStart(time.time_ns(), o.port))
        writer.flush()

    def _loop(self, writer: CaptureWriter, uid: bytes, identity: UsbIdentity | None, started: float) -> CaptureEnd:
        last_progress = 0.0
        while True:
            try:
                host_ns, item = self._queue.get(timeout=LOOP_WAIT_S)
                self._handle(writer, host_ns, item)
                for _ in range(1000):  # a batch, then look at the clock again
                    host_ns, item = self._queue.get_nowait()
                    self._handle(writer, host_ns, item)
                    if self._done:
                        break
            except queue.Empty:
                pass
            now = time.monotonic()
            writer.flush_if_due(now)
            if now - last_progress >= 0.25:
                last_progress = now
                self._update_progress(self.session, now - started)
            if self._done:
                return CaptureEnd.OUTAGE_PAST_END if self._tail_after_outage else CaptureEnd.COMPLETE
            if self._should_stop():
                return CaptureEnd.INTERRUPTED
            if self.session.alive and now - self._last_sample_wall > self._stall_s():
                self._restart_stream(writer, uid)
            if not self.session.alive:
                try:
                    self.session.raise_if_lost()
                except LinkLostError as exc:
                    new = self._reconnect(writer, self.session, uid, identity, str(exc))
                    if isinstance(new, CaptureEnd):
                        return new
                    self.session = new
                    self._last_sample_wall = time.monotonic()

    def _handle(self, writer: CaptureWriter, host_ns: int, got: list[Received | SampleBlock] | bytes) -> None:
        if isinstance(got, bytes):
            writer.raw(got, host_time_ns=host_ns)
            return
        for item in got:
            self._handle_item(writer, host_ns, item)

    def _handle_item(self, writer: CaptureWriter, host_ns: int, item: Received | SampleBlock) -> None:
        if self._done:
            return  # past the end of the run's device time: what the board sent before STREAM_STOP took effect
        if isinstance(item, SampleBlock):
            self._last_sample_wall = time.monotonic()
            self._sample_block(writer, host_ns, item)
            return
        msg = item.message
        if isinstance(msg, Sample):
            self._last_sample_wall = time.monotonic()
            self._sample(writer, host_ns, msg)
        elif isinstance(msg, Status):
            self._last_status = msg
            self._json(writer, layout.STATUS_TOPIC, asdict(msg), host_time_ns=host_ns)
        elif isinstance(msg, Log):
            self._json(
                writer,
                layout.LOG_TOPIC,
                {"level": msg.level, "device_time_ms": msg.device_time_ms, "text": msg.text},
                host_time_ns=host_ns,
            )
            self._json(
                writer, FOXGLOVE_LOG_TOPIC, foxglove_log(msg.level, msg.text, host_ns, "board"), host_time_ns=host_ns
            )

    def _json(self, writer: CaptureWriter, topic: str, record: dict[str, Any], *, host_time_ns: int) -> None:
        """A JSON message; on the device's clock it is logged at the last sample's time (never earlier than
        what it follows)."""
        log_ns = self._last_log_ns if self.options.device_clock else None
        writer.json(topic, record, host_time_ns=host_time_ns, log_time_ns=log_ns)

    def _event(self, writer: CaptureWriter, event: KnownEvent) -> None:
        self._json(writer, layout.EVENT_TOPIC, event_json(event), host_time_ns=event.host_time_ns)

    def _sample(self, writer: CaptureWriter, host_ns: int, s: Sample) -> None:
        if self._origin_us is None:
            self._origin_us = s.device_time_us
        elif self.tracker.starts_new_boot(s.sample_seq):
            # the new boot's clock restarted: its first sample comes one period after the last one kept
            self._origin_us = s.device_time_us - (self._run_us + self._period_us)
        run_us = s.device_time_us - self._origin_us
        if run_us >= round(self.options.duration_s * 1e6):
            if not self._done:
                self._count_tail(writer, host_ns, s)
            self._done = True  # an hour is [0, 3600) s: 360,000 samples at 100 Hz
            return
        seen = self.tracker.add(s.sample_seq)
        if seen.duplicate:
            return
        flags = self._mark_next
        self._mark_next = 0
        if seen.lost_before:
            flags |= layout.HOST_GAP_BEFORE
            self._event(writer, Gap(host_ns, s.sample_seq, seen.lost_before))
        if seen.restarted:
            flags |= layout.HOST_NEW_BOOT
            self._event(writer, DeviceRestart(host_ns, s.sample_seq))
        if self._generation is not None and s.param_generation != self._generation:
            self._event(writer, ParamChange(host_ns, s.sample_seq, s.param_generation))
        self._generation = s.param_generation
        self._run_us = run_us
        self.progress.device_s = (run_us + self._period_us) / 1e6
        self._thermal_step(
            writer, host_ns, s.sample_seq, bool(s.sample_flags & SampleFlag.THERMAL_CLIPPED), s.temp_raw_lsb
        )
        payload = layout.pack_sample_cdr(
            s.device_time_us,
            s.sample_seq,
            s.param_generation,
            s.sample_flags,
            s.gyro_raw_lsb,
            s.accel_raw_lsb,
            s.temp_raw_lsb,
            flags,
            s.pitch_deg,
            s.roll_deg,
        )
        device_ns = None
        if self.options.device_clock:
            if self._clock_anchor_ns is None:
                self._clock_anchor_ns = host_ns  # the first sample's receive time; then the device's run time
            device_ns = self._clock_anchor_ns + run_us * 1000
            self._last_log_ns = device_ns
        writer.sample(
            payload,
            host_time_ns=host_ns,
            device_time_us=s.device_time_us,
            seq=s.sample_seq,
            device_log_time_ns=device_ns,
        )

    def _sample_block(self, writer: CaptureWriter, host_ns: int, block: SampleBlock) -> None:
        """A run of samples: written at once when nothing in it needs a decision (_plain_run), else one by one
        through _sample, which decides exactly as for samples that came alone."""
        run_us = self._plain_run(block)
        if run_us is None:
            for _, sample in block.samples():
                if self._done:
                    return
                self._sample(writer, host_ns, sample)
            return
        rows = block.rows
        self._run_us = int(run_us[-1])
        self.progress.device_s = (self._run_us + self._period_us) / 1e6
        device_ns = None
        if self.options.device_clock and self._clock_anchor_ns is not None:  # _plain_run: set by an earlier sample
            device_ns = self._clock_anchor_ns + run_us * 1000
            self._last_log_ns = int(device_ns[-1])
        self._note_thermal(writer, host_ns, rows)
        writer.samples(
            layout.pack_samples_cdr(rows),
            host_time_ns=host_ns,
            device_time_us=rows["device_time_us"].astype(np.int64),
            seq=rows["sample_seq"].astype(np.int64),
            device_log_time_ns=device_ns,
        )

    def _note_thermal(self, writer: CaptureWriter, host_ns: int, rows: npt.NDArray[np.void]) -> None:
        """The block's samples outside the thermal calibration counted, each exit and return noted (_thermal_step)."""
        clipped = (rows["sample_flags"] & int(SampleFlag.THERMAL_CLIPPED)) != 0
        if not self._outside_cal and not clipped.any():
            return  # the usual block: inside the range (or no compensation), nothing to note
        for seq, c, temp in zip(
            rows["sample_seq"].tolist(), clipped.tolist(), rows["temp_raw_lsb"].tolist(), strict=True
        ):
            self._thermal_step(writer, host_ns, seq, c, temp)

    def _thermal_step(self, writer: CaptureWriter, host_ns: int, seq: int, clipped: bool, temp_raw: int) -> None:
        """One sample's THERMAL_CLIPPED: counted, and an event when the board leaves the calibrated range, and when
        it has been back inside for THERMAL_BACK_S (at the sample it came back at): a die temperature sitting on
        the range's end flips the flag with its reading noise, which would be an event every few samples."""
        if clipped:
            self._out_of_cal += 1
            self._inside_since = None
            if not self._outside_cal:
                self._thermal_event(writer, host_ns, seq, True, temp_raw)
            return
        if not self._outside_cal:
            return
        if self._inside_since is None:
            self._inside_since = (seq, temp_raw, 0)
        first_seq, first_temp, streak = self._inside_since
        self._inside_since = (first_seq, first_temp, streak + 1)
        if (streak + 1) * self._period_us >= THERMAL_BACK_S * 1e6:
            self._thermal_event(writer, host_ns, first_seq, False, first_temp)
            self._inside_since = None

    def _thermal_event(self, writer: CaptureWriter, host_ns: int, seq: int, outside: bool, temp_raw: int) -> None:
        info = self.session.info
        temp_c = temp_raw / info.temp_lsb_per_degc + info.temp_offset_degc if info.temp_lsb_per_degc else math.nan
        self._event(writer, ThermalRange(host_ns, seq, outside, round(temp_c, 3)))
        self._outside_cal = outside

    def _plain_run(self, block: SampleBlock) -> npt.NDArray[np.int64] | None:
        """The run times of a block that continues the stream with nothing to decide (no loss, restart,
        duplicate, parameter change, host flag, nor the run's end); its samples are counted then. None
        (nothing counted) for any other block."""
        if self._origin_us is None or self._mark_next or self._generation is None:
            return None
        if self.options.device_clock and self._clock_anchor_ns is None:
            return None
        rows = block.rows
        if not bool((rows["param_generation"] == self._generation).all()):
            return None
        run_us = rows["device_time_us"].astype(np.int64) - self._origin_us
        if int(run_us.max()) >= round(self.options.duration_s * 1e6):
            return None
        if not self.tracker.add_run(rows["sample_seq"]):
            return None
        return run_us

    def _count_tail(self, writer: CaptureWriter, host_ns: int, first_past: Sample) -> None:
        """The first sample past the run's end: the samples between the last one kept and the end never came
        (an outage that ran past the end, or the board dropping them) and are counted lost; before, such a
        capture said "0 lost, complete" over a run with its end missing."""
        end_us = round(self.options.duration_s * 1e6)
        missing = max(0, -(-(end_us - (self._run_us + self._period_us)) // self._period_us))
        last = self.tracker.last
        if last is not None and not self.tracker.starts_new_boot(first_past.sample_seq):
            missing = min(missing, max(0, (first_past.sample_seq - last - 1) % (1 << 32)))
        if missing == 0:
            return
        self.tracker.lost += missing
        self.tracker.gaps += 1
        self._lost_at_end = missing
        self._tail_after_outage = bool(self._mark_next & layout.HOST_AFTER_RECONNECT)
        self._event(writer, Gap(host_ns, first_past.sample_seq, missing, at_end=True))
        self.progress.device_s = self.options.duration_s

    def _drain(self, writer: CaptureWriter) -> None:
        while True:
            try:
                host_ns, item = self._queue.get_nowait()
            except queue.Empty:
                return
            self._handle(writer, host_ns, item)

    def _stall_s(self) -> float:
        """Wall seconds without a sample, the link up, after which the board is asked what happened."""
        return max(STALL_S, STALL_PERIODS * self._period_us / 1e6)

    def _restart_stream(self, writer: CaptureWriter, uid: bytes) -> None:
        """The stream stopped with the link up. A board that reset wants a new HELLO (it NACKs with WRONG_STATE):
        handshake again and restart the stream; one that answers was stopped by someone else: restart it. A board
        that does not answer is treated as gone (the reconnect path takes over)."""
        self._last_sample_wall = time.monotonic()
        session = self.session
        try:
            try:
                status = session.request(StatusRequest())
                if isinstance(status, Status) and status.status_flags & StatusFlag.SAMPLING:
                    return  # the board streams: the samples are late (a busy host), not missing
                why = "the board stopped streaming"
            except DeviceNackError as exc:
                if exc.reason != NackReason.WRONG_STATE:
                    raise
                info = session.rehandshake()
                self.tracker.new_boot()
                if info.device_uid != uid:
                    raise LinkLostError(
                        f"{session.port_name}: another board ({info.device_uid.hex()}) answered"
                    ) from exc
                why = "the board reset (its MCU restarted and wanted a new HELLO)"
            session.request(StreamStart(streams=STREAMS))
        except (DeviceError, PortError) as exc:
            session.mark_lost(exc)  # no answer: the reconnect path waits for the board
            return
        self._event(writer, StreamRestarted(time.time_ns(), why))

    def _reconnect(
        self, writer: CaptureWriter, old: DeviceSession, uid: bytes, identity: UsbIdentity | None, why: str
    ) -> DeviceSession | CaptureEnd:
        """The board again (same uid), streaming; or DEVICE_LOST after reconnect_timeout_s, or INTERRUPTED as
        soon as a stop is asked (Ctrl-C and SIGTERM are not held until the timeout)."""
        self._link_errors_before += old.stats.errors
        old.close()
        self._drain(writer)
        lost_at = time.time_ns()
        self._event(writer, OutageStart(lost_at, why, self.tracker.last))
        writer.flush()
        self.progress.connected = False
        self._progress_cb(self.progress)
        deadline = time.monotonic() + self.options.reconnect_timeout_s
        while time.monotonic() < deadline:
            if self._should_stop():
                self._outages.append(Outage(lost_at, None, why))
                return CaptureEnd.INTERRUPTED
            port = find_again(self.options.port, identity)
            try:
                session = self._connect(port)
            except DeviceClaimError:
                # the board is back and says what it cannot mean: no reason to wait for it
                self._outages.append(Outage(lost_at, time.time_ns(), why))
                raise
            except (PortError, DeviceError):
                time.sleep(RECONNECT_POLL_S)
                continue
            if session.info.device_uid != uid:
                session.close()
                self._event(writer, WrongBoard(time.time_ns(), port, session.info.device_uid.hex()))
                time.sleep(RECONNECT_POLL_S)
                continue
            try:
                session.request(StreamStart(streams=STREAMS))
            except DeviceClaimError:
                # its stream's first samples did not follow the last ones: waiting longer would only let the
                # device time grow until the jump fits in it
                session.close()
                self._outages.append(Outage(lost_at, time.time_ns(), why))
                raise
            except (DeviceError, PortError):
                session.close()
                continue
            back = time.time_ns()
            self._event(writer, OutageEnd(back, port, (back - lost_at) / 1e9))
            self._outages.append(Outage(lost_at, back, why))
            self._mark_next = layout.HOST_AFTER_RECONNECT
            self.progress.outages += 1
            self.progress.connected = True
            return session
        self._event(writer, GaveUp(time.time_ns(), self.options.reconnect_timeout_s))
        self._outages.append(Outage(lost_at, None, why))
        return CaptureEnd.DEVICE_LOST

    def _update_progress(self, session: DeviceSession, wall_s: float) -> None:
        p = self.progress
        p.samples = self.tracker.received
        p.lost = self.tracker.lost
        p.link_errors = self._link_errors_before + session.stats.errors
        p.wall_s = wall_s
        period = 1.0
        p.rate_hz = (p.samples + p.lost) / p.device_s if p.device_s > period else 0.0
        self._progress_cb(p)

    def _finish(self, writer: CaptureWriter, reason: CaptureEnd, wall_s: float) -> None:
        if writer.failed:
            writer.close()  # after a write error only what was flushed counts; nothing more can be added
            return
        t = self.tracker
        summary = {
            "reason": str(reason),
            "samples": t.received,
            "lost": t.lost,
            "gaps": t.gaps,
            "restarts": t.restarts,
            "duplicates": t.duplicates,
            "outages": [o.to_json() for o in self._outages],
            "device_s": self.progress.device_s,
            "wall_s": wall_s,
            "device_dropped": None if self._last_status is None else self._last_status.samples_dropped,
            "lost_at_end": self._lost_at_end,
            "out_of_cal_samples": self._out_of_cal,
            "device_out_of_cal": None if self._last_status is None else self._last_status.samples_out_of_cal,
        }
        if self._fault is not None:
            summary["fault"] = str(self._fault)  # what the board claimed or streamed, as the CLI said it
        self._event(writer, CaptureStop(time.time_ns(), str(reason)))
        writer.metadata(layout.META_SUMMARY, summary)
        writer.close()

    def _result(self, reason: CaptureEnd, wall_s: float, session: DeviceSession) -> CaptureResult:
        t = self.tracker
        return CaptureResult(
            path=self.options.out,
            reason=reason,
            samples=t.received,
            lost=t.lost,
            gaps=t.gaps,
            outages=self._outages,
            restarts=t.restarts,
            duplicates=t.duplicates,
            link_errors=self._link_errors_before + session.stats.errors,
            device_s=self.progress.device_s,
            wall_s=wall_s,
            device_dropped=None if self._last_status is None else self._last_status.samples_dropped,
            lost_at_end=self._lost_at_end,
            fault="" if self._fault is None else str(self._fault),
            out_of_cal=self._out_of_cal,
        )
