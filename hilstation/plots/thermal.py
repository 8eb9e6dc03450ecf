"""The thermal calibration's figures (`calibrate --thermal --plot DIR`, the report): per sensor, per axis, the
temperature bins' means against the die temperature (heating and cooling apart), the fitted midline over the
range it was fitted on with T_ref marked, and below it what the board's compensation leaves of each bin (its
mean less the fit) at the same scale, with the residual's rms band. Everything is drawn from the record's
thermal section (calib/record_thermal.py): its bins and its coefficients, the compensation as the board applies
it (filters/thermal.py's thermal_offsets)."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg

from hilstation.calib.record_thermal import ThermalSection, ThermalSensorFigures
from hilstation.filters.params import ThermalParams
from hilstation.filters.thermal import thermal_offsets
from hilstation.plots.render import Figure, layout_widget, save_figure, style_plot

F64 = npt.NDArray[np.float64]
Bools = npt.NDArray[np.bool_]

SIZE = (1400, 1000)
HEATING_COLOUR = "#d62728"
COOLING_COLOUR = "#1f77b4"
FIT_COLOUR = "#000000"
T_REF_COLOUR = "#555555"
RMS_BAND_BRUSH = (110, 110, 110, 90)
RMS_EDGE_COLOUR = "#555555"
LEFT_AXIS_PX = 62  # the y axis' width, room for its tick labels ("-0.0015", "1.09") and its title
CURVE_POINTS = 200  # the midline drawn over [T_min, T_max]: a cubic is smooth at this many points
_DASHED = pg.QtCore.Qt.PenStyle.DashLine
_DOTTED = pg.QtCore.Qt.PenStyle.DotLine


class Sensor(enum.Enum):
    """The sensor a figure is of: its name in files and its words on the figure."""

    GYRO = "gyro"
    ACCEL = "accel"

    @property
    def words(self) -> str:
        return "gyro" if self is Sensor.GYRO else "accelerometer"

    @property
    def quantity(self) -> str:
        """What its bins' means are: the gyro's bias, the accelerometer's reading (gravity included)."""
        return "bias" if self is Sensor.GYRO else "reading"

    @property
    def unit(self) -> str:
        return "deg/s" if self is Sensor.GYRO else "g"


@dataclass(frozen=True)
class ThermalPanel:
    """One axis's data as the figure draws it, (M,) per bin in the record's order: the bins' mean temperature
    (degC), direction (heating True), mean (the sensor's unit: deg/s or g), the fit there (at_ref plus what the
    compensation subtracts at that temperature) and what the compensation leaves (mean less fit); the midline
    over [T_min, T_max], (CURVE_POINTS,) each; the record's figures of the axis (order, value at T_ref, rms and
    largest |.| of the residuals, raw peak-to-peak), in the unit."""

    axis: str
    temp_degc: F64
    heating: Bools
    mean: F64
    fit: F64
    compensated: F64
    curve_temp_degc: F64
    curve: F64
    order: int
    at_ref: float
    residual_rms: float
    residual_max: float
    raw_p2p: float

    @property
    def left_percent(self) -> float:
        """The largest residual as a percentage of the raw bins' peak-to-peak (nan when they do not move)."""
        return 100.0 * self.residual_max / self.raw_p2p if self.raw_p2p > 0 else float("nan")


def compensation_params(section: ThermalSection) -> ThermalParams:
    """The compensation the section's fit makes, as the board's parameters hold it (enabled, its T_ref and range,
    the coefficients c1 c2 c3 of each axis in deg/s or g per degC^k)."""

    def orders(s: ThermalSensorFigures) -> tuple[tuple[float, float, float], ...]:
        return tuple((s.axes[0].coeffs[k], s.axes[1].coeffs[k], s.axes[2].coeffs[k]) for k in range(3))

    g, a = orders(section.gyro), orders(section.accel)
    return ThermalParams(
        enable=True,
        t_ref_c=section.t_ref_degc,
        t_min_c=section.t_min_degc,
        t_max_c=section.t_max_degc,
        gyro_c=(g[0], g[1], g[2]),
        accel_c=(a[0], a[1], a[2]),
    )


def thermal_panels(section: ThermalSection, sensor: Sensor) -> tuple[ThermalPanel, ThermalPanel, ThermalPanel]:
    """The three axes of one sensor, from the record's thermal section (its bins and its coefficients)."""
    figures = section.gyro if sensor is Sensor.GYRO else section.accel
    bins = section.bins
    temp = np.asarray(bins.temp_degc, dtype=np.float64)
    heating = np.asarray(bins.heating, dtype=np.bool_)
    means = np.asarray(bins.gyro_dps if sensor is Sensor.GYRO else bins.accel_g, dtype=np.float64).reshape(-1, 3)
    params = compensation_params(section)
    curve_t = np.linspace(section.t_min_degc, section.t_max_degc, CURVE_POINTS)
    at_bins = thermal_offsets(params, temp)
    at_curve = thermal_offsets(params, curve_t)
    pick = 0 if sensor is Sensor.GYRO else 1
    panels = []
    for j, (name, a) in enumerate(zip("xyz", figures.axes, strict=True)):
        fit: F64 = np.asarray(a.at_ref + at_bins[pick][:, j], dtype=np.float64)
        curve: F64 = np.asarray(a.at_ref + at_curve[pick][:, j], dtype=np.float64)
        panels.append(
            ThermalPanel(
                axis=name,
                temp_degc=temp,
                heating=heating,
                mean=means[:, j],
                fit=fit,
                compensated=means[:, j] - fit,
                curve_temp_degc=curve_t,
                curve=curve,
                order=a.order,
                at_ref=a.at_ref,
                residual_rms=a.residual_rms,
                residual_max=a.residual_max,
                raw_p2p=a.raw_p2p,
            )
        )
    return panels[0], panels[1], panels[2]


def _points(plot: Any, temp: F64, values: F64, heating: Bools) -> list[tuple[Any, str]]:
    """The bins as markers: heating red triangles up, cooling blue triangles down; returns (item, legend text)."""
    items = []
    for mask, colour, symbol, label in (
        (heating, HEATING_COLOUR, "t1", "heating bins"),
        (~heating, COOLING_COLOUR, "t", "cooling bins"),
    ):
        if mask.any():
            item = plot.plot(
                temp[mask], values[mask], pen=None, symbol=symbol, symbolSize=7, symbolBrush=colour, symbolPen=None
            )
            items.append((item, label))
    return items


def _t_ref_line(plot: Any, t_ref_degc: float, *, label: bool) -> None:
    line = pg.InfiniteLine(
        t_ref_degc,
        angle=90,
        pen=pg.mkPen(T_REF_COLOUR, width=1.5, style=_DASHED),
        label=f"T_ref {t_ref_degc:.1f} degC" if label else None,
        labelOpts={"position": 0.92, "color": T_REF_COLOUR, "anchors": [(0, 0.5), (0, 0.5)]},
    )
    plot.addItem(line)


def _y_span(p: ThermalPanel) -> tuple[float, float]:
    """The raw panel's y range: the bins and the curve with 8% margins (a flat axis gets its own small span)."""
    lo = float(min(p.mean.min(), p.curve.min()))
    hi = float(max(p.mean.max(), p.curve.max()))
    span = hi - lo
    if span <= 0:
        span = max(abs(hi), 1e-6) * 0.1
    pad = 0.08 * span
    return lo - pad, hi + pad


def thermal_plot(section: ThermalSection, sensor: Sensor) -> tuple[Any, list[tuple[Any, Any]]]:
    """The figure drawn on a GraphicsLayoutWidget (SIZE pixels): a header, then per axis (columns x y z) the bins
    and the fitted midline (top) and what compensation leaves (bottom, the same span of the sensor's unit as the
    top). Returns the layout and the (top, bottom) PlotItems of each axis."""
    panels = thermal_panels(section, sensor)
    unit = sensor.unit
    layout = layout_widget(SIZE)
    enough = (
        ""
        if section.enough
        else "<br><span style='color:#8a4b00'>the run is not enough (the record's notes say why): the fit is shown, "
        "the board's compensation was not turned on from it</span>"
    )
    layout.addLabel(
        f"{sensor.words} {sensor.quantity} against die temperature, {section.t_min_degc:.1f} to "
        f"{section.t_max_degc:.1f} degC, T_ref {section.t_ref_degc:.1f} degC (dashed): top, the temperature bins' "
        "means and the fitted midline;<br>bottom, what the compensation leaves (each bin less the fit) at the same "
        f"scale, the grey band its rms{enough}",
        row=0,
        col=0,
        colspan=3,
        size="12pt",
    )
    x_pad = 0.03 * max(section.t_max_degc - section.t_min_degc, 1.0)
    x_range = (section.t_min_degc - x_pad, section.t_max_degc + x_pad)
    plots: list[tuple[Any, Any]] = []
    for j, p in enumerate(panels):
        top = style_plot(layout.addPlot(row=1, col=j), "die temperature (degC)", f"{sensor.quantity} {p.axis} ({unit})")
        bottom = style_plot(layout.addPlot(row=2, col=j), "die temperature (degC)", f"compensated {p.axis} ({unit})")
        for plot in (top, bottom):
            # the same width for the tick labels of both: the two panels of a column share their temperature axis
            # pixel for pixel (not linked: a link maps one's range onto the other by pixels, and moves both)
            plot.getAxis("left").setWidth(LEFT_AXIS_PX)
        top.setTitle(f"{p.axis}: order {p.order}, {p.at_ref:+.4g} {unit} at T_ref, p-p {p.raw_p2p:.3g}", size="11pt")
        bottom.setTitle(
            f"{p.axis} left: rms {p.residual_rms:.2g}, max {p.residual_max:.2g} ({p.left_percent:.1f}% of p-p)",
            size="11pt",
        )
        _points(top, p.temp_degc, p.mean, p.heating)
        midline = top.plot(p.curve_temp_degc, p.curve, pen=pg.mkPen(FIT_COLOUR, width=2.5))
        top.plot([section.t_ref_degc], [p.at_ref], pen=None, symbol="o", symbolSize=12, symbolBrush="w",
                 symbolPen=pg.mkPen(FIT_COLOUR, width=2))  # fmt: skip
        t0, t1 = section.t_min_degc, section.t_max_degc
        # the band as a curve at +rms filled down to -rms (a FillBetweenItem cannot stand in a legend), its edges dotted
        band = bottom.plot([t0, t1], [p.residual_rms] * 2, pen=None, fillLevel=-p.residual_rms, brush=RMS_BAND_BRUSH)
        for edge in (-p.residual_rms, p.residual_rms):
            bottom.plot([t0, t1], [edge, edge], pen=pg.mkPen(RMS_EDGE_COLOUR, width=1, style=_DOTTED))
        bottom.plot([t0, t1], [0.0, 0.0], pen=pg.mkPen(FIT_COLOUR, width=1))
        markers = _points(bottom, p.temp_degc, p.compensated, p.heating)
        if j == 0:  # one legend for the figure, high in x's compensated panel: what is left lies about 0
            legend = bottom.addLegend(offset=(10, 5), brush=(255, 255, 255, 210))
            for item, label in markers:
                legend.addItem(item, label)
            legend.addItem(midline, "fitted midline, over the range fitted (top)")
            legend.addItem(band, f"&#177; the rms of what is left ({p.residual_rms:.2g} {unit} on x)")
        for plot in (top, bottom):
            _t_ref_line(plot, section.t_ref_degc, label=plot is top)
            plot.setXRange(*x_range, padding=0)
        lo, hi = _y_span(p)
        # the same scale as the top, so that the reduction is what one sees (wider only for a fit that leaves more
        # than half the swing, so that no bin falls outside)
        half = max((hi - lo) / 2, 1.08 * float(np.abs(p.compensated).max()))
        top.setYRange(lo, hi, padding=0)
        bottom.setYRange(-half, half, padding=0)
        plots.append((top, bottom))
    return layout, plots


def thermal_figure(path: Path, section: ThermalSection, sensor: Sensor) -> list[Path]:
    """One sensor's figure as path (PNG, SIZE pixels) and SVG beside it; returns both."""
    layout, _plots = thermal_plot(section, sensor)
    return save_figure(layout, path, SIZE[0], item=layout.scene())


def thermal_figures(folder: Path, section: ThermalSection) -> list[Figure]:
    """thermal-gyro and thermal-accel (PNG and SVG each) in folder, from the record's thermal section."""
    out = []
    for sensor in Sensor:
        png, svg = thermal_figure(folder / f"thermal-{sensor.value}.png", section, sensor)
        out.append(Figure(f"thermal calibration: {sensor.words} {sensor.quantity} against temperature", png, svg))
    return out
