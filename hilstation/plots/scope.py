"""The live scope: a board's gyro (deg/s), accelerometer (g) and pitch/roll (the board's beside the host
chain's, deg), the last WINDOW_S scrolling, drawn from bench.scope.ScopeFeed.

Every sample the feed hands over goes onto the traces (no display decimation: 10 s at 100 Hz is 1,000 points a
trace); the status line counts received, plotted and skipped samples, the stream's loss, restarts and link
errors, and the redraw rate. Space pauses (the samples keep arriving and are kept), A autoscales, the mouse
zooms and pans (wheel, drag; right-drag scales an axis).
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg
from pyqtgraph.Qt import QtCore, QtGui, QtWidgets

from hilstation.bench.scope import ScopeBatch, ScopeCounts, ScopeFeed
from hilstation.errors import UsageError

F64 = npt.NDArray[np.float64]
WINDOW_S = 10.0
FRAME_MS = 33  # about 30 redraws a second
AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")


class _Ring:
    """The last `capacity` samples of every trace, on a continuous time axis (s): a device restart starts its
    clock again at 0, and the ring carries on from where the last boot stopped."""

    def __init__(self, capacity: int, ts_s: float) -> None:
        self.rows = np.zeros((capacity, 11))  # t, gyro xyz, accel xyz, board pitch roll, host pitch roll
        self.size = 0
        self.total = 0
        self._ts_s = ts_s
        self._offset_s = 0.0  # continuous time = device time + offset, for the current boot
        self._last_device_s: float | None = None
        self._last_s = 0.0

    def _continuous(self, t: F64) -> F64:
        prev = np.r_[t[0] if self._last_device_s is None else self._last_device_s, t[:-1]]
        out = np.empty_like(t)
        start = 0
        for i in [*np.flatnonzero(t < prev).tolist(), t.size]:
            out[start:i] = t[start:i] + self._offset_s
            if i < t.size:  # a step back in device time: a new boot, one sample period after the last sample
                last = out[i - 1] if i > 0 else self._last_s
                self._offset_s = last + self._ts_s - t[i]
            start = i
        self._last_device_s, self._last_s = float(t[-1]), float(out[-1])
        return out

    def extend(self, b: ScopeBatch) -> None:
        n = b.size
        if n == 0:
            return
        t = self._continuous(np.asarray(b.t_s, dtype=np.float64))
        new = np.column_stack(
            [t, b.gyro_dps, b.accel_g, b.board_pitch_deg, b.board_roll_deg, b.host_pitch_deg, b.host_roll_deg]
        )
        cap = self.rows.shape[0]
        if n >= cap:
            self.rows[:] = new[-cap:]
            self.size = cap
        else:
            keep = min(self.size, cap - n)
            self.rows[:keep] = self.rows[self.size - keep : self.size]
            self.rows[keep : keep + n] = new
            self.size = keep + n
        self.total += n

    def window(self, span_s: float) -> F64:
        """The rows of the last span_s seconds, time made relative to the newest (so -span_s .. 0)."""
        rows = self.rows[: self.size]
        if rows.shape[0] == 0:
            return rows
        start = int(np.searchsorted(rows[:, 0], rows[-1, 0] - span_s))
        out = rows[start:].copy()
        out[:, 0] -= rows[-1, 0]
        return out


@dataclass(frozen=True)
class ScopeResult:
    """What the scope showed: the feed's counts at the end, samples put on the traces, frames drawn and the
    redraw rate (frames per second of the run)."""

    counts: ScopeCounts
    plotted: int
    frames: int
    seconds: float

    @property
    def frames_per_s(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0


class ScopeWindow(QtWidgets.QMainWindow):  # type: ignore[misc]
    """The scope's window around an opened feed."""

    def __init__(self, feed: ScopeFeed, *, window_s: float = WINDOW_S, frame_ms: int = FRAME_MS) -> None:
        super().__init__()
        self.feed = feed
        self.window_s = window_s
        info = feed.board  # an opened feed's
        ts_s = info.sample_period_us / 1e6
        self.ring = _Ring(max(2000, round(2 * window_s / ts_s)), ts_s)
        self.frames = 0
        self.paused = False
        self._started = time.monotonic()
        self._finished: ScopeResult | None = None
        self.picture: Path | None = None  # where finish() saves the window's picture
        self.setWindowTitle(f"hilstation scope: {info.board_name} on {feed.port}")
        self._build()
        self._timer = QtCore.QTimer(self)
        self._timer.timeout.connect(self.tick)
        self._timer.start(frame_ms)

    def _build(self) -> None:
        pg.setConfigOptions(antialias=False, foreground="k", background="w")
        layout = pg.GraphicsLayoutWidget()
        self.setCentralWidget(layout)
        self.plots: list[Any] = []
        self.curves: list[Any] = []
        specs = (
            ("gyro (deg/s)", [(f"gyro {a}", c, None) for a, c in zip("xyz", AXIS_COLOURS, strict=True)]),
            ("accelerometer (g)", [(f"accel {a}", c, None) for a, c in zip("xyz", AXIS_COLOURS, strict=True)]),
            (
                "pitch / roll (deg)",
                [
                    ("board pitch", "#2ca02c", None),
                    ("board roll", "#d62728", None),
                    ("host pitch", "#000000", QtCore.Qt.PenStyle.DashLine),
                    ("host roll", "#7f7f7f", QtCore.Qt.PenStyle.DashLine),
                ],
            ),
        )
        for row, (label, traces) in enumerate(specs):
            plot = layout.addPlot(row=row, col=0)
            plot.showGrid(x=True, y=True, alpha=0.25)
            plot.setLabel("left", label)
            plot.setLabel("bottom", "time (s, 0 = newest sample)")
            plot.addLegend(offset=(10, 5), brush=(255, 255, 255, 210))
            for side in ("left", "bottom"):
                plot.getAxis(side).enableAutoSIPrefix(False)  # the units are in the labels
            plot.setXRange(-self.window_s, 0, padding=0)
            for name, colour, style in traces:
                pen = pg.mkPen(colour, width=1.5) if style is None else pg.mkPen(colour, width=1.5, style=style)
                self.curves.append(plot.plot([], [], pen=pen, name=name))  # every point drawn: no decimation
            if self.plots:
                plot.setXLink(self.plots[0])
            self.plots.append(plot)
        bar = self.addToolBar("scope")
        self.pause_action = QtGui.QAction("Pause (space)", self, checkable=True)
        self.pause_action.setShortcut(QtGui.QKeySequence(QtCore.Qt.Key.Key_Space))
        self.pause_action.toggled.connect(self.set_paused)
        bar.addAction(self.pause_action)
        autoscale = QtGui.QAction("Autoscale (a)", self)
        autoscale.setShortcut(QtGui.QKeySequence(QtCore.Qt.Key.Key_A))
        autoscale.triggered.connect(self.autoscale)
        bar.addAction(autoscale)
        self.status = QtWidgets.QLabel("")
        self.statusBar().addWidget(self.status, 1)

    def set_paused(self, on: bool) -> None:
        """Freeze the traces (samples keep arriving and are kept; zoom and pan the frozen view)."""
        self.paused = on

    def autoscale(self) -> None:
        for plot in self.plots:
            plot.enableAutoRange(axis="y")
            plot.setXRange(-self.window_s, 0, padding=0)

    def tick(self) -> None:
        """Take what arrived, add it to the traces, redraw (unless paused), update the counters."""
        self.ring.extend(self.feed.take())
        if not self.paused:
            rows = self.ring.window(self.window_s)
            for k, curve in enumerate(self.curves):
                curve.setData(rows[:, 0], rows[:, k + 1])
            self.frames += 1
        self.status.setText(self.status_line())

    def status_line(self) -> str:
        c = self.feed.counts()
        elapsed = max(1e-9, time.monotonic() - self._started)
        paused = "PAUSED · " if self.paused else ""
        return (
            f"{paused}received {c.received:,} · plotted {self.ring.total:,} · display skipped {c.skipped:,} · "
            f"lost {c.lost:,} in {c.gaps} gaps · restarts {c.restarts} · link errors {c.link_errors} · "
            f"{self.frames / elapsed:.1f} frames/s"
        )

    def save_picture(self, path: Path) -> None:
        """The window as it looks now, as PNG."""
        path.parent.mkdir(parents=True, exist_ok=True)
        if not self.grab().save(str(path), "PNG"):
            raise UsageError(f"cannot write {path}")

    def finish(self) -> ScopeResult:
        """Stop the stream, take every sample the board sent before it stopped, and return the counts."""
        if self._finished is None:
            if self.picture is not None:
                self.save_picture(self.picture)
            self._timer.stop()
            seconds = time.monotonic() - self._started
            try:
                self.feed.stop_stream()
            finally:
                self.ring.extend(self.feed.take())
            self._finished = ScopeResult(self.feed.counts(), self.ring.total, self.frames, seconds)
        return self._finished

    def closeEvent(self, event: Any) -> None:  # noqa: N802 (Qt's name)
        self.finish()
        super().closeEvent(event)


def run_scope(
    feed: ScopeFeed,
    *,
    duration_s: float | None = None,
    picture: Path | None = None,
    on_ready: Callable[[], None] | None = None,
) -> ScopeResult:
    """Show the scope on an opened feed until the window is closed (or duration_s has passed); picture: save the
    window as PNG when it closes; on_ready: called once the window is up and closes on SIGTERM."""
    app = pg.mkQApp("hilstation scope")
    window = ScopeWindow(feed)
    window.picture = picture
    window.resize(1200, 900)
    window.show()
    # SIGTERM and SIGINT close the window as its close button does (the counts are still printed); Python runs
    # the handler at the next frame's tick
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: window.close())
    if on_ready is not None:
        on_ready()
    if duration_s is not None:
        QtCore.QTimer.singleShot(int(duration_s * 1000), window.close)
    app.exec()
    return window.finish()
