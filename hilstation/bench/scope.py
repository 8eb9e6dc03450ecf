"""The live scope's feed: a board's stream handed to a display in batches, every sample kept until the display
takes it, with the host's own filter chain run on the raw counts beside the board's (no drawing here:
hilstation/plots/scope.py draws).

Nothing is dropped between the port and the display unless the display stops taking for longer than
MAX_PENDING_S of stream; then the oldest are let go and counted as skipped, so received = taken + skipped
always holds, and a scope that froze says by how much.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import IO

import numpy as np
import numpy.typing as npt

from hilstation.bench.board import LIVE_STREAMS
from hilstation.bench.progress import Cancel
from hilstation.capture.loss import SequenceTracker
from hilstation.device import DeviceSession
from hilstation.device.params import read_values
from hilstation.errors import InternalError, UsageError
from hilstation.filters import FilterChain, FilterParams
from hilstation.filters.board import params_of_device
from hilstation.protocol import Received
from hilstation.protocol.messages import DeviceInfo, Sample, Status, StreamStart, StreamStop

F64 = npt.NDArray[np.float64]
READY = "scope: window open"  # what `hilstation scope` prints on stdout once its window is up
MAX_PENDING_S = 60.0  # of stream at the board's rate, waiting for the display


@dataclass(frozen=True)
class ScopeBatch:
    """The samples received since the last take, in order. t_s: (B,) device time, s. gyro_dps, accel_g: (B, 3).
    board_*_deg: the board's own filtered angles; host_*_deg: the host chain's on the same raw counts."""

    t_s: F64
    gyro_dps: F64
    accel_g: F64
    board_pitch_deg: F64
    board_roll_deg: F64
    host_pitch_deg: F64
    host_roll_deg: F64

    @property
    def size(self) -> int:
        return int(self.t_s.size)


@dataclass(frozen=True)
class ScopeCounts:
    """received: samples from the port; taken: handed to the display; skipped: let go because the display fell
    behind by more than MAX_PENDING_S. lost, gaps, restarts: the stream's own (from sample_seq). link_errors:
    the decoder's damaged frames."""

    received: int
    taken: int
    skipped: int
    lost: int
    gaps: int
    restarts: int
    link_errors: int
    status: Status | None


class ScopeFeed:
    """Open a board, start its stream, hand every sample to the display. Call take() from one thread."""

    def __init__(self, port: str, *, max_pending_s: float = MAX_PENDING_S) -> None:
        self.port = port
        self._max_pending_s = max_pending_s
        self._lock = threading.Lock()
        self._pending: list[Sample] = []
        self._seq = SequenceTracker()
        self._status: Status | None = None
        self._taken = 0
        self._skipped = 0
        self._max_pending = 6000
        self._session: DeviceSession | None = None
        self._chain: FilterChain | None = None
        self._generation: int | None = None
        self._restarts_seen = 0
        self.info: DeviceInfo | None = None

    def open(self) -> DeviceInfo:
        """Connect, read the board's parameters for the host chain, start the SAMPLE and STATUS streams."""
        session = self._session = DeviceSession(self.port, on_stream=self._sink)
        info = self.info = session.info
        self._max_pending = max(1, round(self._max_pending_s * 1e6 / max(1, info.sample_period_us)))
        self._chain = FilterChain(self._read_params(session, info))
        session.request(StreamStart(streams=LIVE_STREAMS))
        return info

    @property
    def board(self) -> DeviceInfo:
        """The board's DEVICE_INFO, once the feed is open."""
        if self.info is None:
            raise InternalError(f"the scope feed of {self.port} is used before it is opened (ScopeFeed.open)")
        return self.info

    def _read_params(self, session: DeviceSession, info: DeviceInfo) -> FilterParams:
        values = read_values(session)
        self._generation = values.generation
        return params_of_device(values.bits, info)

    def _sink(self, item: Received) -> None:
        msg = item.message
        if isinstance(msg, Sample):
            with self._lock:
                self._seq.add(msg.sample_seq)
                self._pending.append(msg)
                over = len(self._pending) - self._max_pending
                if over > 0:
                    del self._pending[:over]
                    self._skipped += over
        elif isinstance(msg, Status):
            with self._lock:
                self._status = msg

    @property
    def params(self) -> FilterParams | None:
        """The host chain's parameters (the board's, as last read)."""
        return None if self._chain is None else self._chain.params

    def take(self) -> ScopeBatch:
        """Every sample received since the last take, with the host chain's angles."""
        with self._lock:
            rows, self._pending = self._pending, []
            self._taken += len(rows)
            restarts = self._seq.restarts
        return self._batch(rows, restarts)

    def _batch(self, rows: list[Sample], restarts: int) -> ScopeBatch:
        n = len(rows)
        info, chain = self.board, self._chain
        if chain is None:
            raise InternalError(f"the scope feed of {self.port} has no host chain before it is opened")
        if restarts != self._restarts_seen:  # a new boot: the board's chain started again, so does the host's
            self._restarts_seen = restarts
            chain.reset()
        if n and rows[-1].param_generation != self._generation and self._session is not None:
            # the board's parameters changed (a push): follow them, as the firmware does between two samples
            chain.retune(self._read_params(self._session, info))
        gyro = np.array([s.gyro_raw_lsb for s in rows], dtype=np.int64).reshape(n, 3)
        accel = np.array([s.accel_raw_lsb for s in rows], dtype=np.int64).reshape(n, 3)
        temp = np.fromiter((s.temp_raw_lsb for s in rows), dtype=np.int64, count=n)
        if n == 0:
            empty = np.zeros(0)
            return ScopeBatch(empty, np.zeros((0, 3)), np.zeros((0, 3)), empty, empty, empty, empty)
        out = chain.process(gyro, accel, temp)
        return ScopeBatch(
            np.fromiter((s.device_time_us for s in rows), dtype=np.float64, count=n) / 1e6,
            gyro / info.gyro_lsb_per_dps,
            accel / info.accel_lsb_per_g,
            np.fromiter((s.pitch_deg for s in rows), dtype=np.float64, count=n),
            np.fromiter((s.roll_deg for s in rows), dtype=np.float64, count=n),
            out.pitch_deg.astype(np.float64),
            out.roll_deg.astype(np.float64),
        )

    def counts(self) -> ScopeCounts:
        with self._lock:
            t = self._seq
            received, lost, gaps, restarts = t.received, t.lost, t.gaps, t.restarts
            taken, skipped, status = self._taken, self._skipped, self._status
        errors = 0 if self._session is None else self._session.stats.errors
        return ScopeCounts(received, taken, skipped, lost, gaps, restarts, errors, status)

    def stop_stream(self) -> None:
        """Stop the board's streams (the samples already received stay to be taken)."""
        if self._session is not None and self._session.alive:
            self._session.request(StreamStop(streams=LIVE_STREAMS))

    def close(self) -> None:
        if self._session is not None:
            self._session.close()
            self._session = None


def scope_process(port: str, cancel: Cancel, *, extra: Sequence[str] = ()) -> str:
    """`hilstation scope --port PORT` as a child process (Qt needs a main thread of its own, which a UI that
    already has an event loop cannot give), until its window closes or cancel is asked for (the window is then
    closed, as its close button would). Returns the scope's summary line; raises UsageError with its error."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hilstation", "scope", "--port", port, *extra],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # the child says READY on stdout once its window is up and it closes on SIGTERM; a stop asked for before
    # that waits for it (a SIGTERM during start-up would kill it before it could say what it showed)
    ready = threading.Event()

    def watch(stream: IO[str]) -> None:
        for line in stream:
            if line.strip() == READY:
                ready.set()

    if proc.stdout is None or proc.stderr is None:
        raise InternalError("the scope process was started without its pipes")
    reader = threading.Thread(target=watch, args=(proc.stdout,), daemon=True)
    reader.start()
    signalled = False
    while True:
        try:
            proc.wait(timeout=0.1)
            break
        except subprocess.TimeoutExpired:
            if cancel.requested and ready.is_set() and not signalled:
                proc.send_signal(signal.SIGTERM)
                signalled = True
    reader.join(timeout=5)
    lines = [line for line in proc.stderr.read().splitlines() if line.strip()]
    summary = next((line for line in reversed(lines) if line.startswith("scope: ")), None)
    if proc.returncode != 0 or summary is None:
        last = lines[-1] if lines else f"exit status {proc.returncode}"
        raise UsageError(last.removeprefix("hilstation: error: "))
    return summary
