"""A pyqtgraph canvas for files: white background, grid, labels, PNG and SVG export."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyqtgraph as pg
from pyqtgraph.exporters import ImageExporter

from hilstation.errors import UsageError
from hilstation.plots.display import require_qt_platform


@dataclass(frozen=True)
class Figure:
    """A figure written as PNG and as SVG beside it, with the title a page gives it."""

    title: str
    png: Path
    svg: Path


def qt_app(name: str = "hilstation") -> Any:
    """The QApplication (created if needed), after checking that Qt can load its platform plugin here: without
    its system libraries Qt aborts the process, so a UsageError (one line naming the packages) comes first."""
    require_qt_platform("the figures")
    return pg.mkQApp(name)


def plot_widget(title: str, x_label: str, y_label: str, *, size: tuple[int, int] = (1400, 900)) -> Any:
    """A PlotWidget ready to draw on (creates the QApplication if needed, offscreen without a display)."""
    pg.setConfigOptions(antialias=True, foreground="k", background="w")
    qt_app()
    widget = pg.PlotWidget()
    widget.setTitle(title, size="12pt")
    widget.setFixedSize(*size)  # offscreen, resize() alone leaves the scene at Qt's default 640 x 480
    for side, label in (("bottom", x_label), ("left", y_label)):
        widget.setLabel(side, label, **{"font-size": "11pt"})
        widget.getAxis(side).enableAutoSIPrefix(False)  # units are in the label; no hidden x0.001
    widget.showGrid(x=True, y=True, alpha=0.25)
    return widget


def layout_widget(size: tuple[int, int]) -> Any:
    """A GraphicsLayoutWidget (several plots in rows) ready to draw on, white, of a fixed size in pixels."""
    pg.setConfigOptions(antialias=True, foreground="k", background="w")
    qt_app()
    layout = pg.GraphicsLayoutWidget()
    layout.setFixedSize(*size)
    return layout


def style_plot(plot: Any, x_label: str, y_label: str) -> Any:
    """Grid, 11 pt axis labels, no hidden SI prefixes (the units are in the labels); returns plot."""
    plot.showGrid(x=True, y=True, alpha=0.25)
    for side, label in (("bottom", x_label), ("left", y_label)):
        plot.setLabel(side, label, **{"font-size": "11pt"})
        plot.getAxis(side).enableAutoSIPrefix(False)
    return plot


def save_png(widget: Any, path: Path, width: int = 1400, *, item: Any = None) -> None:
    """The widget as a PNG `width` pixels wide (the fonts scale with width / the widget's width). item: what to
    export, default the widget's plot (a layout of several plots gives its scene)."""
    widget.show()  # lay the scene out at the widget's size (offscreen: nothing appears)
    pg.mkQApp().processEvents()
    exporter = ImageExporter(widget.plotItem if item is None else item)
    exporter.parameters()["width"] = width
    _write(path, lambda: exporter.export(str(path)))


def save_figure(widget: Any, path: Path, width: int = 1400, *, item: Any = None) -> list[Path]:
    """The widget as PNG at path and as SVG beside it (path with .svg); returns both paths."""
    from hilstation.plots.svg import export_svg  # noqa: PLC0415 (the exporter's patch loads only for figures)

    save_png(widget, path, width, item=item)
    svg = path.with_suffix(".svg")
    _write(svg, lambda: export_svg(widget.plotItem if item is None else item, svg))
    return [path, svg]


def _write(path: Path, export: Any) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        export()
    except OSError as exc:
        raise UsageError(f"cannot write {path}: {exc.strerror or exc}") from None
    if not path.exists():
        raise UsageError(f"cannot write {path}")
