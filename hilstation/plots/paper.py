"""The paper's figures 4, 5 and 6 from a stationary capture (Lassak and Draganova, 2016):
4, the stationary angular velocity with its sigma; 5, the drift of the angle integrated from the raw rate;
6, the accelerometer-derived angle beside the complementary filter's output, each with its sigma.
Long traces are drawn as envelopes (plots/envelope.py): nothing an hour holds is left out of the picture."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg

from hilstation.calib.calibrate import Stationary
from hilstation.filters import FilterParams, run_chain
from hilstation.filters.tilt import accel_pitch_roll_deg
from hilstation.plots.allan import AXIS_COLOURS
from hilstation.plots.envelope import envelope
from hilstation.plots.render import layout_widget, plot_widget, save_figure, style_plot

F64 = npt.NDArray[np.float64]
SIZE = (1400, 1000)
_DASHED = pg.QtCore.Qt.PenStyle.DashLine
ACCEL_ANGLE_COLOUR = "#999999"
CF_COLOUR = "#1f77b4"


def _minutes(n: int, ts_s: float) -> F64:
    return np.asarray(np.arange(n) * ts_s / 60.0, dtype=np.float64)


def _sigma_lines(plot: Any, t_min: F64, mean: float, sigma: float, colour: str) -> None:
    for level in (mean - sigma, mean + sigma):
        plot.plot([t_min[0], t_min[-1]], [level, level], pen=pg.mkPen(colour, width=2, style=_DASHED))


def _header(layout: Any, text: str) -> None:
    layout.addLabel(text, row=0, col=0, size="12pt")


def rate_figure(path: Path, rate_dps: F64, ts_s: float) -> list[Path]:
    """Figure 4: each axis's rate (deg/s) over the run, its mean and mean +- sigma (dashed), sigma in the legend.
    rate_dps: (N, 3), the still stretches one after the other."""
    layout = layout_widget(SIZE)
    t = _minutes(rate_dps.shape[0], ts_s)
    _header(layout, f"stationary angular velocity over {t[-1]:.0f} min (the paper's figure 4); dashed: mean +- sigma")
    plots: list[Any] = []
    for j, axis in enumerate("xyz"):
        plot = style_plot(layout.addPlot(row=j + 1, col=0), "time (min)", f"rate {axis} (deg/s)")
        plot.addLegend(offset=(-10, 5))
        y = rate_dps[:, j]
        mean, sigma = float(y.mean()), float(y.std(ddof=1))
        colour = AXIS_COLOURS[axis]
        et, ey = envelope(t, y)
        plot.plot(
            et, ey, pen=pg.mkPen(colour, width=1), name=f"{axis}: sigma {sigma:.4f} deg/s, mean {mean:+.4f} deg/s"
        )
        _sigma_lines(plot, t, mean, sigma, "#000000")
        if plots:
            plot.setXLink(plots[0])
        plots.append(plot)
    return save_figure(layout, path, SIZE[0], item=layout.scene())


def drift_figure(path: Path, rate_dps: F64, ts_s: float, st: Stationary) -> list[Path]:
    """Figure 5: the rate integrated over time, per axis: raw (solid) and bias removed (dashed), deg.
    rate_dps: (N, 3), the still stretches `st` used, one after the other."""
    t_min = _minutes(rate_dps.shape[0], ts_s)
    w = plot_widget(
        f"gyro angle integrated from the raw rate over {st.duration_s / 60:.0f} min (the paper's figure 5; "
        "bias removed: dashed)",
        "time (min)",
        "angle (deg)",
    )
    w.addLegend(offset=(10, 10))
    step = max(1, rate_dps.shape[0] // 4_000)  # a smooth curve: 4k points an axis look the same, keep the SVG small
    for j, g in enumerate(st.gyro):
        colour = AXIS_COLOURS[g.axis]
        raw = np.cumsum(rate_dps[:, j]) * ts_s
        fixed = np.cumsum(rate_dps[:, j] - g.bias_dps) * ts_s
        w.plot(
            t_min[::step],
            raw[::step],
            pen=pg.mkPen(colour, width=2),
            name=f"{g.axis}: {g.drift_deg:+.2f} deg at the end (bias {g.bias_dps:+.4f} deg/s)",
        )
        w.plot(t_min[::step], fixed[::step], pen=pg.mkPen(colour, width=1, style=_DASHED))
    return save_figure(w, path)


def angle_figure(
    path: Path,
    gyro_raw_lsb: npt.ArrayLike,
    accel_raw_lsb: npt.ArrayLike,
    params: FilterParams,
    params_label: str,
    *,
    temp_degc: npt.ArrayLike | None = None,
) -> list[Path]:
    """Figure 6: pitch and roll from the accelerometer alone (grey) and out of the filter chain with params
    (blue), deg, each with its sigma in the legend. Counts (N, 3) of the still stretches; temp_degc: their die
    temperatures (N,), degC, for a chain whose thermal compensation is on (without them it is drawn off, and
    the title says so)."""
    gyro = np.asarray(gyro_raw_lsb)
    accel = np.asarray(accel_raw_lsb)
    temp_raw_lsb = None
    if params.thermal.enable and temp_degc is None:
        params = dataclasses.replace(params, thermal=dataclasses.replace(params.thermal, enable=False))
        params_label += " (thermal compensation off: the capture holds no temperature)"
    elif params.thermal.enable:
        # the chain reads the temperature as the board does, from counts in its scale: these give back temp_degc
        t = np.asarray(temp_degc, dtype=np.float64)
        temp_raw_lsb = (t - params.temp_offset_degc) * params.temp_lsb_per_degc
    out = run_chain(params, gyro.astype(np.int64), accel.astype(np.int64), temp_raw_lsb)
    acc_pitch, acc_roll = accel_pitch_roll_deg(
        accel.astype(np.float64) / params.accel_lsb_per_g - params.accel_offset_g
    )
    t = _minutes(gyro.shape[0], params.ts_s)
    layout = layout_widget(SIZE)
    _header(layout, f"accelerometer angle and the complementary filter's output (the paper's figure 6): {params_label}")
    first = None
    for row, (name, accel_deg, cf_deg) in enumerate(
        (("pitch", acc_pitch, out.pitch_deg), ("roll", acc_roll, out.roll_deg))
    ):
        plot = style_plot(layout.addPlot(row=row + 1, col=0), "time (min)", f"{name} (deg)")
        plot.addLegend(offset=(-10, 5))
        for values, colour, label in (
            (accel_deg, ACCEL_ANGLE_COLOUR, "accelerometer alone"),
            (cf_deg, CF_COLOUR, "filter chain"),
        ):
            y = np.asarray(values, dtype=np.float64)
            et, ey = envelope(t, y)
            plot.plot(et, ey, pen=pg.mkPen(colour, width=1), name=f"{label}: sigma {y.std(ddof=1):.4f} deg")
        if first is None:
            first = plot
        else:
            plot.setXLink(first)
    return save_figure(layout, path, SIZE[0], item=layout.scene())
