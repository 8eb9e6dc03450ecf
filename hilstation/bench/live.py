"""What a live view shows of a running stream, gathered on the session's reader thread (no UI here).

The last WINDOW_S of device time of samples (for the plots and the means), exact loss from sample_seq
while the stream runs (a stream stopped on purpose and started again is a pause, not loss), the board's
last STATUS, its LOG lines, and the link's error count.

The samples are kept as rows of one preallocated numpy ring, never as a Python object each: 10 s at 10x real
time is 10,000 samples, and as objects they made every full garbage collection of the process walk them
(100-150 ms with the TUI's own objects: every thread stops, the reader too, and a board at 10x dropped what it
could not send meanwhile). A read's run of samples (a SampleBlock) goes in with one copy (`take`, the session's
read sink); a single Sample (a workflow's tap) as one row.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from hilstation.capture.loss import SequenceTracker
from hilstation.protocol import Received
from hilstation.protocol.messages import Log, Sample, Status
from hilstation.protocol.sample_block import SAMPLE_ROW, SampleBlock

WINDOW_S = 10.0  # device time kept for the plots and the means
MAX_KEPT = 20_000  # samples, whatever the rate (2 kHz for 10 s)
LOG_LINES = 200

F64 = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class LogLine:
    level: int
    device_time_ms: int
    text: str


@dataclass(frozen=True)
class LiveView:
    """A snapshot for the screen. Rates in deg/s, accelerations in g, angles in deg, times in s.

    t_s: (N,) device time of each kept sample relative to the newest (so -10 .. 0). gyro_dps, accel_g: (N, 3).
    pitch_deg, roll_deg: (N,) the board's own filtered angles. temp_raw_lsb: (N,) the die temperature's counts (the
    board's DEVICE_INFO gives their scale and offset: temp_lsb_per_degc, temp_offset_degc)."""

    samples: int
    lost: int
    gaps: int
    restarts: int
    rate_hz: float
    t_s: F64
    gyro_dps: F64
    accel_g: F64
    pitch_deg: F64
    roll_deg: F64
    generation: int | None
    device_time_s: float  # of the newest sample (0 when none)
    status: Status | None
    logs: tuple[LogLine, ...]  # the last LOG_LINES lines
    log_total: int  # LOG lines received in all (a UI shows the ones it has not shown yet)
    temp_raw_lsb: F64 = field(default_factory=lambda: np.zeros(0))

    @property
    def gyro_mean_dps(self) -> tuple[float, float, float] | None:
        return _mean3(self.gyro_dps)

    @property
    def accel_mean_g(self) -> tuple[float, float, float] | None:
        return _mean3(self.accel_g)


def _mean3(a: F64) -> tuple[float, float, float] | None:
    if a.shape[0] == 0:
        return None
    m = a.mean(axis=0)
    return (float(m[0]), float(m[1]), float(m[2]))


class LiveStream:
    """A stream sink (call it with every Received, or `take` a read's items): counts samples and gaps, keeps the
    last WINDOW_S."""

    def __init__(self, gyro_lsb_per_dps: float = 14.375, accel_lsb_per_g: float = 256.0) -> None:
        self._lock = threading.Lock()
        self._gyro_scale = gyro_lsb_per_dps
        self._accel_scale = accel_lsb_per_g
        self._ring = np.zeros(MAX_KEPT, dtype=SAMPLE_ROW)  # the newest MAX_KEPT samples, in arrival order
        self._written = 0  # rows ever written: the next goes at _written % MAX_KEPT
        self._seq = SequenceTracker()  # the capture's own loss accounting (wraps, restarts, duplicates)
        self._status: Status | None = None
        self._logs: deque[LogLine] = deque(maxlen=LOG_LINES)
        self._log_total = 0

    def set_scales(self, gyro_lsb_per_dps: float, accel_lsb_per_g: float) -> None:
        """The board's own scales, from its DEVICE_INFO."""
        with self._lock:
            self._gyro_scale, self._accel_scale = gyro_lsb_per_dps, accel_lsb_per_g

    def resumed(self) -> None:
        """The stream is being started again after a stop: what the board produced meanwhile is not loss.

        Call it before the STREAM_START request (the STREAM_STOP's answer came after every sample sent before it)."""
        with self._lock:
            self._seq.resumed()

    def __call__(self, item: Received) -> None:
        msg = item.message
        with self._lock:
            if isinstance(msg, Sample):
                self._seq.add(msg.sample_seq)
                row = np.zeros(1, dtype=SAMPLE_ROW)[0]
                row["sample_seq"], row["device_time_us"] = msg.sample_seq, msg.device_time_us
                row["gyro_raw_lsb"], row["accel_raw_lsb"] = msg.gyro_raw_lsb, msg.accel_raw_lsb
                row["temp_raw_lsb"], row["sample_flags"] = msg.temp_raw_lsb, msg.sample_flags
                row["param_generation"], row["pitch_deg"], row["roll_deg"] = (
                    msg.param_generation,
                    msg.pitch_deg,
                    msg.roll_deg,
                )
                self._ring[self._written % MAX_KEPT] = row
                self._written += 1
            elif isinstance(msg, Status):
                self._status = msg
            elif isinstance(msg, Log):
                self._logs.append(LogLine(msg.level, msg.device_time_ms, msg.text))
                self._log_total += 1

    def take(self, items: list[Received | SampleBlock]) -> None:
        """A read's stream items (DeviceSession's on_read): a run of samples goes into the ring in one copy."""
        for item in items:
            if isinstance(item, SampleBlock):
                self._take_rows(item.rows)
            else:
                self(item)

    def _take_rows(self, rows: npt.NDArray[np.void]) -> None:
        with self._lock:
            seqs = rows["sample_seq"]
            if not self._seq.add_run(seqs):
                for seq in seqs.tolist():
                    self._seq.add(seq)
            rows = rows[-MAX_KEPT:]
            at = self._written % MAX_KEPT
            first = min(len(rows), MAX_KEPT - at)
            self._ring[at : at + first] = rows[:first]
            self._ring[: len(rows) - first] = rows[first:]
            self._written += len(rows)

    @property
    def samples(self) -> int:
        with self._lock:
            return self._seq.received

    def view(self) -> LiveView:
        with self._lock:
            n = min(self._written, MAX_KEPT)
            at = self._written % MAX_KEPT
            recent = np.concatenate((self._ring[at:], self._ring[:at])) if self._written > MAX_KEPT else self._ring[:n]
            recent = recent.copy()
            t = self._seq
            counts = (t.received, t.lost, t.gaps, t.restarts)
            status, logs, log_total = self._status, tuple(self._logs), self._log_total
            gyro_scale, accel_scale = self._gyro_scale, self._accel_scale
        if n:  # the last WINDOW_S of device time (a board that rebooted starts its clock again: only the new run)
            time_all = recent["device_time_us"].astype(np.int64)
            newest = int(time_all[-1])
            recent = recent[(time_all >= newest - int(WINDOW_S * 1e6)) & (time_all <= newest)]
        n = len(recent)
        time_us = recent["device_time_us"].astype(np.int64)
        gyro = recent["gyro_raw_lsb"].astype(np.float64).reshape(n, 3) / gyro_scale
        accel = recent["accel_raw_lsb"].astype(np.float64).reshape(n, 3) / accel_scale
        pitch = recent["pitch_deg"].astype(np.float64)
        temp = recent["temp_raw_lsb"].astype(np.float64)
        roll = recent["roll_deg"].astype(np.float64)
        span_us = int(time_us[-1] - time_us[0]) if n > 1 else 0
        rate = (n - 1) / (span_us / 1e6) if span_us > 0 else 0.0
        t_s = (time_us - time_us[-1]) / 1e6 if n else np.zeros(0)
        generation = int(recent["param_generation"][-1]) if n else None
        newest_s = float(time_us[-1]) / 1e6 if n else 0.0
        return LiveView(
            *counts, rate, t_s, gyro, accel, pitch, roll, generation, newest_s, status, logs, log_total, temp
        )
