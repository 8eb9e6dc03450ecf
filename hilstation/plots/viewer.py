"""The capture browser: every sample of a capture (an hour is 360,000 points a trace) with pyqtgraph's
peak downsampling and clip-to-view, so that zooming stays smooth; the capture's events marked (gaps, outages,
restarts, parameter changes); a region, linked across the plots, whose span's Allan deviation is drawn below.
Data from bench/view.py."""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pyqtgraph as pg
from pyqtgraph.Qt import QtCore, QtWidgets

from hilstation.bench.view import CaptureView
from hilstation.errors import UsageError
from hilstation.plots.log_axes import log_ticks

AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")
EVENT_COLOURS = {"gap": "#ff7f0e", "outage_start": "#d62728", "outage_end": "#2ca02c", "param_change": "#9467bd"}
DEFAULT_EVENT_COLOUR = "#000000"


class ViewerWindow(QtWidgets.QMainWindow):  # type: ignore[misc]
    """The browser of one capture."""

    def __init__(self, view: CaptureView) -> None:
        super().__init__()
        self.view = view
        self.setWindowTitle(f"hilstation view: {view.path.name} ({view.board})")
        pg.setConfigOptions(antialias=False, foreground="k", background="w")
        layout = pg.GraphicsLayoutWidget()
        self.setCentralWidget(layout)
        self.time_plots: list[Any] = []
        self.curves: list[Any] = []
        self.regions: list[Any] = []
        self.event_lines: list[Any] = []
        self._syncing = False
        traces: list[tuple[str, list[tuple[str, Any, str]]]] = [
            ("gyro (deg/s)", [(f"gyro {a}", view.gyro_dps[:, j], AXIS_COLOURS[j]) for j, a in enumerate("xyz")]),
            ("accel (g)", [(f"accel {a}", view.accel_g[:, j], AXIS_COLOURS[j]) for j, a in enumerate("xyz")]),
            ("board angle (deg)", [("pitch", view.pitch_deg, "#2ca02c"), ("roll", view.roll_deg, "#d62728")]),
        ]
        if view.temp_degc is not None:
            traces.append(("temperature (degC)", [("die", view.temp_degc, "#8c564b")]))
        span = (float(view.t_s[0]), float(view.t_s[-1]))
        for row, (label, series) in enumerate(traces):
            plot = layout.addPlot(row=row, col=0)
            plot.showGrid(x=True, y=True, alpha=0.25)
            plot.setLabel("left", label)
            for side in ("left", "bottom"):
                plot.getAxis(side).enableAutoSIPrefix(False)
            plot.setDownsampling(auto=True, mode="peak")  # at most about two points a pixel column
            plot.setClipToView(True)  # only what is in view is downsampled and drawn
            plot.addLegend(offset=(10, 5), brush=(255, 255, 255, 200))
            for name, y, colour in series:
                self.curves.append(plot.plot(view.t_s, y, pen=pg.mkPen(colour, width=1), name=name))
            if self.time_plots:
                plot.setXLink(self.time_plots[0])
            self._mark_events(plot, labelled=row == 0)
            # the whole capture selected at first: the Allan plot opens on what calibrate would see
            region = pg.LinearRegionItem(values=span, brush=(70, 130, 180, 40))
            region.sigRegionChanged.connect(self._sync_regions)
            region.sigRegionChangeFinished.connect(self._region_done)
            plot.addItem(region)
            self.regions.append(region)
            self.time_plots.append(plot)
        self.time_plots[-1].setLabel("bottom", "time on the sample clock (s)")
        self.allan_plot = layout.addPlot(row=len(traces), col=0)
        self.allan_plot.setLogMode(x=True, y=True)
        self.allan_plot.showGrid(x=True, y=True, alpha=0.25)
        self.allan_plot.setLabel("left", "gyro Allan deviation (deg/s)")
        self.allan_plot.setLabel("bottom", "averaging time tau (s), of the selected span")
        for side in ("left", "bottom"):
            self.allan_plot.getAxis(side).enableAutoSIPrefix(False)
        self.allan_plot.addLegend(offset=(-10, 5), brush=(255, 255, 255, 200))
        self.allan_curves = [
            self.allan_plot.plot([], [], pen=pg.mkPen(c, width=2), symbol="o", symbolSize=4, symbolBrush=c,
                                 symbolPen=None, name=f"gyro {a}")
            for a, c in zip("xyz", AXIS_COLOURS, strict=True)
        ]  # fmt: skip
        layout.ci.layout.setRowStretchFactor(len(traces), 2)
        self.status = QtWidgets.QLabel("")
        self.statusBar().addWidget(self.status, 1)
        self.allan_seconds = 0.0
        self._region_done()

    def _mark_events(self, plot: Any, *, labelled: bool) -> None:
        shown = 0
        for mark in self.view.marks:
            colour = EVENT_COLOURS.get(mark.kind, DEFAULT_EVENT_COLOUR)
            opts: dict[str, Any] = {}
            if labelled and mark.kind != "gap":  # gaps can be many; their lines say enough
                # labels of events close together stand at different heights
                position = (0.95, 0.75, 0.55, 0.35)[shown % 4]
                shown += 1
                opts = {
                    "label": mark.label,
                    "labelOpts": {"position": position, "color": colour, "fill": (255, 255, 255, 200)},
                }
            line = pg.InfiniteLine(mark.time_s, angle=90, pen=pg.mkPen(colour, width=1), movable=False, **opts)
            plot.addItem(line)
            self.event_lines.append(line)

    def _sync_regions(self, moved: Any) -> None:
        if self._syncing:
            return
        self._syncing = True
        try:
            for region in self.regions:
                if region is not moved:
                    region.setRegion(moved.getRegion())
        finally:
            self._syncing = False

    def select(self, t0_s: float, t1_s: float) -> None:
        """Select the span [t0_s, t1_s] (s on the sample clock), as dragging the region would."""
        self.regions[0].setRegion((t0_s, t1_s))
        self._region_done()

    def _region_done(self, *_: Any) -> None:
        t0, t1 = self.regions[0].getRegion()
        started = time.perf_counter()
        curves = self.view.gyro_allan(t0, t1)
        self.allan_seconds = time.perf_counter() - started
        start, stop = self.view.span(t0, t1)
        for k, curve in enumerate(self.allan_curves):
            if curves:
                curve.setData(curves[k].tau_s, curves[k].adev)
            else:
                curve.setData([], [])
        if curves:
            tau = curves[0].tau_s
            adev = np.concatenate([c.adev for c in curves])
            self.allan_plot.getAxis("bottom").setTicks(log_ticks(float(tau[0]), float(tau[-1])))
            self.allan_plot.getAxis("left").setTicks(log_ticks(float(adev.min()), float(adev.max())))
            self.allan_plot.setXRange(math.log10(tau[0]), math.log10(tau[-1]), padding=0.02)
        v = self.view
        self.status.setText(
            f"{v.path.name}: {v.samples:,} samples at {1 / v.ts_s:g} Hz, {v.lost_samples:,} lost, "
            f"{len(v.marks)} events · selected {t0:.1f}-{t1:.1f} s ({stop - start:,} samples); its Allan deviation "
            f"took {1000 * self.allan_seconds:.0f} ms"
            + ("" if curves else " (too short for an Allan deviation)")
            + (f" · NOTE: {v.truncated}" if v.truncated else "")
        )

    def save_picture(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        if not self.grab().save(str(path), "PNG"):
            raise UsageError(f"cannot write {path}")


def run_viewer(
    view: CaptureView,
    *,
    duration_s: float | None = None,
    picture: Path | None = None,
    select_s: tuple[float, float] | None = None,
    on_ready: Callable[[], None] | None = None,
) -> None:
    """Show the browser until its window is closed (or duration_s has passed); select_s: the span selected at
    the start; picture: save the window as PNG when it closes."""
    app = pg.mkQApp("hilstation view")
    window = ViewerWindow(view)
    window.resize(1400, 1000)
    if select_s is not None:
        window.select(*select_s)
    window.show()
    closing: list[bool] = []

    def close() -> None:
        if not closing:
            closing.append(True)
            if picture is not None:
                window.save_picture(picture)
            window.close()

    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: close())
    timer = QtCore.QTimer(window)  # Python's signal handlers run only while Python code does
    timer.timeout.connect(lambda: None)
    timer.start(100)
    if on_ready is not None:
        on_ready()
    if duration_s is not None:
        QtCore.QTimer.singleShot(int(duration_s * 1000), close)
    app.exec()
