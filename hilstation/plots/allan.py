"""The Allan deviation figure as IEEE 952 and the paper draw it: each axis's curve with its 95% interval and
the fitted model, each reported term's asymptote through its read-off point (N at tau = 1 s, K at 3 s, B on
the flat part at 0.6643 B, Q at sqrt(3) s), a key of the five slopes (-1, -1/2, 0, +1/2, +1), decade ticks,
and, where the model leaves the data's 95% interval, a line saying where and what that means."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pyqtgraph as pg

from hilstation.calib.allan import SLOPES, TERMS, AllanCurve, NoiseFit, ReadOff, model_misfit, read_off, term_adev
from hilstation.calib.record_sections import AllanFigures, TermFigures
from hilstation.plots.log_axes import set_log_axes
from hilstation.plots.render import plot_widget, save_figure
from hilstation.units import G_MPS2

F64 = npt.NDArray[np.float64]
AXIS_COLOURS = {"x": "#d62728", "y": "#2ca02c", "z": "#1f77b4"}
TERM_COLOURS = {"Q": "#9467bd", "N": "#ff7f0e", "B": "#17becf", "K": "#8c564b", "R": "#e377c2"}
SLOPE_KEY_COLOUR = "#000000"
# a model is said to miss the data where it is outside the 95% interval and off by more than this factor: at
# short taus the intervals are a percent wide, and a model 2% off there is no visible miss
MISFIT_RATIO = 1.15
SLOPE_TEXT = {"Q": "-1", "N": "-1/2", "B": "0", "K": "+1/2", "R": "+1"}

# how each term is labelled: (factor from the rate's units per second, unit)
GYRO_READOUT: dict[str, tuple[float, str]] = {
    "Q": (1.0, "deg"),
    "N": (60.0, "deg/&#8730;h"),
    "B": (3600.0, "deg/h"),
    "K": (216000.0, "deg/h/&#8730;h"),
    "R": (3600.0 * 3600.0, "deg/h&#178;"),
}
ACCEL_READOUT: dict[str, tuple[float, str]] = {
    "Q": (1000.0, "mg&#183;s"),
    "N": (G_MPS2 * 60.0, "m/s/&#8730;h"),
    "B": (1000.0, "mg"),
    "K": (1000.0, "mg/&#8730;s"),
    "R": (1000.0, "mg/s"),
}


@dataclass(frozen=True)
class AllanAxis:
    """One axis of the figure. model_adev: the fitted model at curve.tau_s (None: no model). terms: the reported
    terms' read-off points. model_terms: the terms the model holds, as the legend says them."""

    axis: str
    curve: AllanCurve
    model_adev: F64 | None
    terms: tuple[ReadOff, ...]
    model_terms: str


def axis_from_fit(axis: str, curve: AllanCurve, fit: NoiseFit) -> AllanAxis:
    """The figure's axis from a calibration's curve and fit: the model of every fitted term."""
    reported = tuple(read_off(t.name, t.value, t.tau_range_s) for t in fit.terms.values() if t.value is not None)
    used = [n for n in TERMS if fit.coefficients.get(n, 0.0) > 0]
    return AllanAxis(axis, curve, fit.model_adev(curve.tau_s), reported, _terms_text(used, fit.terms))


def axis_from_record(axis: str, allan: AllanFigures, terms: Mapping[str, TermFigures], ts_s: float) -> AllanAxis:
    """The figure's axis from a record's gyro.<axis> or accel.<axis> figures: its stored curve, and a model of
    the terms it reports (the fit's unreported terms are not in a record)."""
    tau = np.asarray(allan.tau_s, dtype=np.float64)
    zeros = np.zeros_like(tau)
    curve = AllanCurve(
        tau,
        np.asarray(allan.adev, dtype=np.float64),
        np.asarray(allan.ci95_lo, dtype=np.float64),
        np.asarray(allan.ci95_hi, dtype=np.float64),
        zeros,
        0,
        ts_s,
        zeros,
    )
    reported: list[ReadOff] = []
    for name in TERMS:
        t = terms.get(name)
        if t is not None and t.value is not None:
            reported.append(read_off(name, t.value, t.tau_range_s))
    model = None
    if reported:
        model = np.sqrt(np.sum([term_adev(r.name, r.value, tau) ** 2 for r in reported], axis=0))
    text = " + ".join(r.name for r in reported) + " (the record's reported terms)" if reported else "none"
    return AllanAxis(axis, curve, model, tuple(reported), text)


def _terms_text(used: Sequence[str], terms: Mapping[str, Any]) -> str:
    missing = [n for n in TERMS if n not in used and n in terms and n != "R"]
    text = " + ".join(used) if used else "none"
    return f"{text} ({', '.join(missing)} not found)" if missing else text


def plot_ranges(axes: Sequence[AllanAxis]) -> tuple[tuple[float, float], tuple[float, float]]:
    """The tau (s) and deviation ranges the figure shows."""
    tau = np.concatenate([a.curve.tau_s for a in axes])
    lo = np.concatenate([a.curve.lo[a.curve.lo > 0] for a in axes] + [a.curve.adev for a in axes])
    hi = np.concatenate([a.curve.hi for a in axes])
    return (float(tau.min()), float(tau.max())), (float(lo.min()) / 3.0, float(hi.max()) * 1.5)


SLOPE_KEY_DECADES = 0.5


def slope_key_origin(x_range: tuple[float, float], y_range: tuple[float, float]) -> tuple[float, float]:
    """Where the slope key's lines start, in log10 view coordinates: the lower left of the plot."""
    return math.log10(x_range[0]) + 0.12, math.log10(y_range[0]) + 0.75


def _slope_key(w: Any, x_range: tuple[float, float], y_range: tuple[float, float]) -> None:
    """The five slopes from one point in the lower left, half a decade long, each labelled."""
    x0, y0 = slope_key_origin(x_range, y_range)
    span = SLOPE_KEY_DECADES
    pen = pg.mkPen(SLOPE_KEY_COLOUR, width=1.5)
    for name in TERMS:
        slope = SLOPES[name]
        w.plot([10**x0, 10 ** (x0 + span)], [10**y0, 10 ** (y0 + slope * span)], pen=pen)
        label = pg.TextItem(f"{SLOPE_TEXT[name]} {name}", color=SLOPE_KEY_COLOUR, anchor=(0, 0.5))
        label.setPos(x0 + span + 0.02, y0 + slope * span)
        w.addItem(label)
    title = pg.TextItem("slopes", color=SLOPE_KEY_COLOUR, anchor=(0, 1))
    title.setPos(x0, y0 + 0.55)
    w.addItem(title)


def _term_line(w: Any, r: ReadOff, x_range: tuple[float, float], named: bool) -> None:
    """The term's asymptote a decade either side of its read-off point (within the plot), and the point."""
    colour = TERM_COLOURS[r.name]
    lo = max(x_range[0], r.tau_s / 10.0)
    hi = min(x_range[1], r.tau_s * 10.0)
    tau = np.logspace(math.log10(lo), math.log10(hi), 20)
    name = f"{r.name} asymptote, slope {SLOPE_TEXT[r.name]}" if named else None
    w.plot(
        tau,
        term_adev(r.name, r.value, tau),
        pen=pg.mkPen(colour, width=2, style=pg.QtCore.Qt.PenStyle.DashDotLine),
        name=name,
    )
    w.plot(
        [r.tau_s],
        [r.adev],
        pen=None,
        symbol="o",
        symbolSize=12,
        symbolBrush="w",
        symbolPen=pg.mkPen(colour, width=2.5),
    )


def read_off_lines(axes: Sequence[AllanAxis], readout: Mapping[str, tuple[float, str]]) -> list[str]:
    """Per axis, its reported terms as read off: "x: N 0.292 deg/&#8730;h at 1 s, B 3.18 deg/h at 250 s"."""
    lines = []
    for a in axes:
        parts = []
        for r in a.terms:
            factor, unit = readout[r.name]
            parts.append(f"{r.name} {r.value * factor:.3g} {unit} at {r.tau_s:.3g} s")
        lines.append(f"{a.axis}: {', '.join(parts) if parts else 'no term reported'}")
    return lines


def _read_off_table(
    w: Any,
    axes: Sequence[AllanAxis],
    readout: Mapping[str, tuple[float, str]],
    x_range: tuple[float, float],
    y_range: tuple[float, float],
) -> None:
    """The read-off values, one line an axis in its colour, low in the middle of the plot (the points are often
    within a pixel of each other: labels beside them would overlap)."""
    rows = "".join(
        f"<div style='color:{AXIS_COLOURS.get(a.axis, '#000')}'>{line}</div>"
        for a, line in zip(axes, read_off_lines(axes, readout), strict=True)
    )
    box = pg.TextItem(
        html=f"<div style='font-size:10pt'><b>read off (rings)</b>{rows}</div>",
        anchor=(0.5, 1),
        fill=(255, 255, 255, 220),
        border=pg.mkPen("#888888"),
    )
    box.setPos((math.log10(x_range[0]) + math.log10(x_range[1])) / 2, math.log10(y_range[0]) + 0.08)
    w.addItem(box)


def allan_figure(
    path: Path, title: str, unit: str, axes: Sequence[AllanAxis], readout: Mapping[str, tuple[float, str]]
) -> list[Path]:
    """The figure as path (PNG) and beside it SVG; returns both. unit: the rate's unit (deg/s, g)."""
    return save_figure(allan_plot(title, unit, axes, readout), path)


def allan_plot(title: str, unit: str, axes: Sequence[AllanAxis], readout: Mapping[str, tuple[float, str]]) -> Any:
    """The figure drawn on a PlotWidget (log10 of tau and of the deviation are its view coordinates)."""
    w = plot_widget(title, "averaging time tau (s)", f"Allan deviation ({unit})")
    x_range, y_range = plot_ranges(axes)
    w.setLogMode(x=True, y=True)
    w.addLegend(offset=(-10, 10))
    dashed, dotted = pg.QtCore.Qt.PenStyle.DashLine, pg.QtCore.Qt.PenStyle.DotLine
    notes: list[str] = []
    named: set[str] = set()
    for a in axes:
        c, colour = a.curve, AXIS_COLOURS.get(a.axis, "#000000")
        w.plot(
            c.tau_s,
            c.adev,
            pen=pg.mkPen(colour, width=2),
            symbol="o",
            symbolSize=4,
            symbolBrush=colour,
            symbolPen=None,
            name=f"{a.axis}",
        )
        band = pg.mkPen(colour, width=1, style=dotted)
        w.plot(c.tau_s, np.maximum(c.lo, y_range[0]), pen=band)
        w.plot(c.tau_s, c.hi, pen=band)
        if a.model_adev is not None:
            w.plot(
                c.tau_s,
                a.model_adev,
                pen=pg.mkPen(colour, width=1.5, style=dashed),
                name=f"{a.axis} model: {a.model_terms}",
            )
            off = model_misfit(c, a.model_adev, min_ratio=MISFIT_RATIO)
            if off:
                spans = ", ".join(f"{lo:.3g}-{hi:.3g} s" for lo, hi in off)
                notes.append(f"{a.axis}: {spans}")
        for r in a.terms:
            _term_line(w, r, x_range, r.name not in named)
            named.add(r.name)
    _slope_key(w, x_range, y_range)
    _read_off_table(w, axes, readout, x_range, y_range)
    set_log_axes(w.plotItem, x_range, y_range)
    if notes:
        w.setTitle(
            f"{title}<br><span style='font-size:10pt'>the model leaves the 95% interval at {'; '.join(notes)}: "
            "a noise none of the IEEE 952 terms describes there (correlated or periodic)</span>",
            size="12pt",
        )
    return w
