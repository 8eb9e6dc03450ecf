"""The tuner's frequency-response figure: each path's and the output's magnitude and phase, paper vs winner."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg

from hilstation.plots.log_axes import log_ticks
from hilstation.plots.render import qt_app, save_figure
from hilstation.tune.response import Response

_GYRO, _ACCEL, _TOTAL = "#1f77b4", "#2ca02c", "#d62728"
SIZE = (1400, 1000)


LOW_HZ, HIGH_HZ = 0.01, 20.0  # beyond 20 Hz the windows' nulls make both paths noise, not signal
POINTS_PER_DECADE = 60


def _plot(layout: Any, row: int, y_label: str) -> Any:
    plot = layout.addPlot(row=row, col=0)
    plot.setLogMode(x=True, y=False)
    plot.showGrid(x=True, y=True, alpha=0.25)
    plot.setLabel("bottom", "frequency (Hz)", **{"font-size": "11pt"})
    plot.setLabel("left", y_label, **{"font-size": "11pt"})
    for side in ("bottom", "left"):
        plot.getAxis(side).enableAutoSIPrefix(False)
    plot.getAxis("bottom").setTicks(log_ticks(LOW_HZ, HIGH_HZ))
    plot.setXRange(np.log10(LOW_HZ), np.log10(HIGH_HZ), padding=0.01)
    plot.addLegend(offset=(10, -10))
    return plot


def _curves(mag: Any, phase: Any, r: Response, label: str, style: Any) -> None:
    f = np.asarray(r.freqs_hz)
    keep = f <= HIGH_HZ * 1.0001
    f = f[keep]
    r = Response(
        f,
        r.gyro_db[keep],
        r.gyro_phase_deg[keep],
        r.accel_db[keep],
        r.accel_phase_deg[keep],
        r.total_db[keep],
        r.total_phase_deg[keep],
        r.crossover_hz,
    )
    for values, colour, path in ((r.gyro_db, _GYRO, "gyro path"), (r.accel_db, _ACCEL, "accelerometer path")):
        mag.plot(f, values, pen=pg.mkPen(colour, width=2, style=style), name=f"{label}: {path}")
    mag.plot(f, r.total_db, pen=pg.mkPen(_TOTAL, width=2, style=style), name=f"{label}: output")
    phase.plot(f, r.total_phase_deg, pen=pg.mkPen(_TOTAL, width=2, style=style), name=f"{label}: output")
    for values, colour in ((r.gyro_phase_deg, _GYRO), (r.accel_phase_deg, _ACCEL)):
        phase.plot(f, values, pen=pg.mkPen(colour, width=1, style=style))
    for plot in (mag, phase):
        line = pg.InfiniteLine(np.log10(r.crossover_hz), angle=90, pen=pg.mkPen("#555555", width=1, style=style))
        plot.addItem(line)


def dense_frequencies_hz() -> npt.NDArray[np.float64]:
    """The figure's frequencies: LOW_HZ to HIGH_HZ, POINTS_PER_DECADE a decade (Hz)."""
    n = int(np.ceil(np.log10(HIGH_HZ / LOW_HZ) * POINTS_PER_DECADE)) + 1
    return np.asarray(np.logspace(np.log10(LOW_HZ), np.log10(HIGH_HZ), n), dtype=np.float64)


def response_png(path: Path, paper: Response, winner: Response, *, paper_label: str, winner_label: str) -> None:
    """Magnitude (dB) and phase (deg) against frequency (Hz, log, 0.01-20 Hz): the paper's configuration
    dashed, the winner solid; grey verticals at each crossover (Hz). Give responses at dense_frequencies_hz()
    for smooth curves."""
    pg.setConfigOptions(antialias=True, foreground="k", background="w")
    qt_app()
    layout = pg.GraphicsLayoutWidget()
    layout.setFixedSize(*SIZE)
    layout.addLabel(
        f"frequency response to the true angle: {winner_label} (solid, crossover {winner.crossover_hz:.3f} Hz) "
        f"vs {paper_label} (dashed, {paper.crossover_hz:.3f} Hz)",
        row=0,
        col=0,
        size="12pt",
    )
    mag = _plot(layout, 1, "magnitude (dB)")
    phase = _plot(layout, 2, "phase (deg, negative = lag)")
    phase.setXLink(mag)
    mag.setYRange(-60, 6)
    phase.setYRange(-200, 100)
    _curves(mag, phase, paper, "paper", pg.QtCore.Qt.PenStyle.DashLine)
    _curves(mag, phase, winner, "winner", pg.QtCore.Qt.PenStyle.SolidLine)
    save_figure(layout, path, SIZE[0], item=layout.scene())
