"""The calibration figures: Allan deviation per axis with 95% intervals and the fitted model, and the
raw-integrated gyro angle over the run before and after removing the bias (the paper's figure 5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg

from hilstation.calib.allan import AllanCurve, NoiseFit
from hilstation.calib.calibrate import Stationary
from hilstation.plots.render import plot_widget, save_png

AXIS_COLOURS = {"x": "#d62728", "y": "#2ca02c", "z": "#1f77b4"}


def _allan(path: Path, title: str, unit: str, axes: list[tuple[str, AllanCurve, NoiseFit]]) -> None:
    w = plot_widget(title, "averaging time tau (s)", f"Allan deviation ({unit})")
    w.setLogMode(x=True, y=True)
    w.addLegend(offset=(-10, 10))
    dashed = pg.QtCore.Qt.PenStyle.DashLine
    for axis, curve, fit in axes:
        colour = AXIS_COLOURS[axis]
        w.plot(
            curve.tau_s,
            curve.adev,
            pen=pg.mkPen(colour, width=2),
            symbol="o",
            symbolSize=4,
            symbolBrush=colour,
            symbolPen=None,
            name=f"{axis}",
        )
        band = pg.mkPen(colour, width=1, style=pg.QtCore.Qt.PenStyle.DotLine)
        w.plot(curve.tau_s, curve.lo, pen=band)
        w.plot(curve.tau_s, curve.hi, pen=band)
        w.plot(
            curve.tau_s,
            fit.model_adev(curve.tau_s),
            pen=pg.mkPen(colour, width=1, style=dashed),
            name=f"{axis} fitted IEEE 952 model",
        )
    save_png(w, path)


def allan_pngs(folder: Path, st: Stationary) -> list[Path]:
    """allan-gyro.png (deg/s) and allan-accel.png (g); returns the paths."""
    gyro = folder / "allan-gyro.png"
    accel = folder / "allan-accel.png"
    _allan(
        gyro,
        "gyro Allan deviation, 95% intervals (dotted), fitted model (dashed)",
        "deg/s",
        [(g.axis, g.curve, g.fit) for g in st.gyro],
    )
    _allan(
        accel,
        "accelerometer Allan deviation, 95% intervals (dotted), fitted model (dashed)",
        "g",
        [(a.axis, a.curve, a.fit) for a in st.accel],
    )
    return [gyro, accel]


def drift_png(path: Path, gyro_dps: npt.NDArray[np.float64], ts_s: float, st: Stationary) -> Path:
    """The rate of the still stretches integrated over time, per axis: raw (solid) and bias removed (dashed).

    gyro_dps: the whole record, shape (N, 3); the stretches the calibration used are taken from `st`, one after
    the other (the time axis counts used time)."""
    rate = st.used_samples(gyro_dps)
    t_min = np.arange(rate.shape[0]) * ts_s / 60.0
    w = plot_widget(
        f"gyro angle integrated from the raw rate over {st.duration_s / 60:.0f} min (bias removed: dashed)",
        "time (min)",
        "angle (deg)",
    )
    w.addLegend(offset=(10, 10))
    step = max(1, rate.shape[0] // 20_000)  # a line of 20k points per axis looks the same and draws fast
    for j, g in enumerate(st.gyro):
        colour = AXIS_COLOURS[g.axis]
        raw = np.cumsum(rate[:, j]) * ts_s
        fixed = np.cumsum(rate[:, j] - g.bias_dps) * ts_s
        w.plot(
            t_min[::step],
            raw[::step],
            pen=pg.mkPen(colour, width=2),
            name=f"{g.axis}: {g.drift_deg:+.2f} deg at the end (bias {g.bias_dps:+.4f} deg/s)",
        )
        w.plot(t_min[::step], fixed[::step], pen=pg.mkPen(colour, width=1, style=pg.QtCore.Qt.PenStyle.DashLine))
    save_png(w, path)
    return path
