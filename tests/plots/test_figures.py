"""The report figures rendered offscreen and read back pixel by pixel: the Allan figure's asymptotes at their
slopes through their read-off points, the slope key's five slopes, the traces where the data says, decade
ticks, the note where the model misses the data; the paper's figures 4-6; PNG and SVG of each."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hilstation.calib.allan import allan_curves, fit_noise, model_misfit
from hilstation.calib.record_json import Fields
from hilstation.calib.record_sections import AccelFigures
from hilstation.filters import FilterParams
from hilstation.plots import paper
from hilstation.plots.allan import (
    GYRO_READOUT,
    SLOPE_KEY_DECADES,
    allan_figure,
    allan_plot,
    axis_from_fit,
    axis_from_record,
    plot_ranges,
    slope_key_origin,
)
from hilstation.plots.log_axes import log_ticks
from hilstation.plots.render import save_png

TS_S = 0.01
N_TRUE = 0.005  # deg/s/sqrt(Hz), white rate noise


def _pixels(path: Path) -> np.ndarray:
    """The PNG as an (H, W, 3) uint8 array."""
    from PySide6.QtGui import QImage

    image = QImage(str(path)).convertToFormat(QImage.Format.Format_RGB888)
    h, w, stride = image.height(), image.width(), image.bytesPerLine()
    return np.frombuffer(bytes(image.constBits()), dtype=np.uint8).reshape(h, stride)[:, : 3 * w].reshape(h, w, 3)


def _near(px: np.ndarray, rgb: str, tol: int = 40) -> np.ndarray:
    """Mask of pixels within tol of the colour #rrggbb on every channel."""
    target = np.array([int(rgb[i : i + 2], 16) for i in (1, 3, 5)])
    return np.all(np.abs(px.astype(int) - target) <= tol, axis=2)


class Mapping:
    """Pixel position of log10 view coordinates in a PNG exported from the widget's plot at scale 1."""

    def __init__(self, w: Any) -> None:
        item = w.plotItem
        vb = item.vb
        top_left = item.sceneBoundingRect().topLeft()
        rect = vb.sceneBoundingRect()
        self.left, self.top = rect.left() - top_left.x(), rect.top() - top_left.y()
        self.width, self.height = rect.width(), rect.height()
        (self.x0, self.x1), (self.y0, self.y1) = vb.viewRange()

    def pixel(self, lx: float, ly: float) -> tuple[int, int]:
        col = self.left + (lx - self.x0) / (self.x1 - self.x0) * self.width
        row = self.top + (self.y1 - ly) / (self.y1 - self.y0) * self.height
        return round(col), round(row)

    def view(self, col: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lx = self.x0 + (col - self.left) / self.width * (self.x1 - self.x0)
        ly = self.y1 - (row - self.top) / self.height * (self.y1 - self.y0)
        return lx, ly


def _white_axis(seed: int = 3, n: int = 200_000, wander: float = 0.0) -> Any:
    rng = np.random.default_rng(seed)
    rate = rng.normal(0.0, N_TRUE / math.sqrt(TS_S), n)
    if wander:  # a Gauss-Markov wander of 3 s correlation time: a bump no IEEE 952 term has
        a = math.exp(-TS_S / 3.0)
        drive = rng.normal(0.0, wander * math.sqrt(1 - a * a), n)
        gm = np.empty(n)
        acc = 0.0
        for i in range(n):
            acc = a * acc + drive[i]
            gm[i] = acc
        rate = rate + gm
    curve = allan_curves(rate, TS_S)[0]
    return axis_from_fit("y", curve, fit_noise(curve))


@pytest.fixture(scope="module")
def white(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Any, np.ndarray, Mapping]:
    axis = _white_axis()
    w = allan_plot("white rate noise", "deg/s", [axis], GYRO_READOUT)
    path = tmp_path_factory.mktemp("allan") / "allan.png"
    save_png(w, path)
    return axis, w, _pixels(path), Mapping(w)


def test_the_n_asymptote_has_slope_minus_a_half_through_its_read_off_point_at_one_second(white: Any) -> None:
    axis, _w, px, m = white
    (n_term,) = [r for r in axis.terms if r.name == "N"]
    assert n_term.value == pytest.approx(N_TRUE, rel=0.03) and n_term.tau_s == 1.0
    rows, cols = np.nonzero(_near(px, "#ff7f0e", tol=30))
    lx, ly = m.view(cols.astype(float), rows.astype(float))
    on_line = np.abs(lx) < 0.95  # the dash-dot line, a decade either side of 1 s (the ring is at lx = 0)
    slope, intercept = np.polyfit(lx[on_line], ly[on_line], 1)
    assert slope == pytest.approx(-0.5, abs=0.03)
    assert intercept == pytest.approx(math.log10(n_term.value), abs=0.02)
    # the read-off ring: orange pixels all round the point (1 s, N)
    col, row = m.pixel(0.0, math.log10(n_term.value))
    ring = _near(px[row - 9 : row + 10, col - 9 : col + 10], "#ff7f0e", tol=30)
    assert ring[:9].any() and ring[10:].any() and ring[:, :9].any() and ring[:, 10:].any()


def test_the_slope_key_draws_all_five_slopes(white: Any) -> None:
    axis, _w, px, m = white
    x_range, y_range = plot_ranges([axis])
    x0, y0 = slope_key_origin(x_range, y_range)
    dark = px.sum(axis=2) < 250
    for slope in (-1.0, -0.5, 0.0, 0.5, 1.0):
        for along in (0.3, 0.8):
            col, row = m.pixel(x0 + along * SLOPE_KEY_DECADES, y0 + slope * along * SLOPE_KEY_DECADES)
            assert dark[row - 2 : row + 3, col - 2 : col + 3].any(), (slope, along)
    # and nowhere between two of them (the lines are five, not a filled fan)
    col, row = m.pixel(x0 + 0.8 * SLOPE_KEY_DECADES, y0 + 0.25 * 0.8 * SLOPE_KEY_DECADES)
    assert not dark[row - 1 : row + 2, col - 1 : col + 2].any()


def test_the_curve_is_drawn_in_its_axis_colour_where_the_data_says(white: Any) -> None:
    axis, _w, px, m = white
    green = _near(px, "#2ca02c", tol=45)
    for i in (5, 15, 25):
        col, row = m.pixel(math.log10(axis.curve.tau_s[i]), math.log10(axis.curve.adev[i]))
        assert green[row - 3 : row + 4, col - 3 : col + 4].any(), i
    # far from the curve, no green: a decade above it at 0.1 s
    col, row = m.pixel(-1.0, math.log10(axis.curve.adev[10]) + 1.0)
    assert not green[row - 3 : row + 4, col - 3 : col + 4].any()


def test_log_axes_label_decades_only(white: Any) -> None:
    _axis, w, _px, _m = white
    for side in ("left", "bottom"):
        major, minor = w.getAxis(side)._tickLevels
        labels = [text for _pos, text in major]
        assert labels and all(t in {"1e-5", "0.0001", "0.001", "0.01", "0.1", "1", "10", "100", "1000"} for t in labels)
        assert all(text == "" for _pos, text in minor)
    assert log_ticks(0.01, 900)[0] == [
        (-2.0, "0.01"),
        (-1.0, "0.1"),
        (0.0, "1"),
        (1.0, "10"),
        (2.0, "100"),
        (3.0, "1000"),
    ]


def test_a_model_that_misses_the_data_is_said_and_one_that_follows_it_is_not(tmp_path: Path) -> None:
    follows = _white_axis()
    assert model_misfit(follows.curve, follows.model_adev, min_ratio=1.15) == []
    bumped = _white_axis(wander=0.02, n=120_000)
    misses = model_misfit(bumped.curve, bumped.model_adev, min_ratio=1.15)
    assert misses, "a Gauss-Markov bump is beyond Q, N, B, K"
    w = allan_plot("bumped", "deg/s", [bumped], GYRO_READOUT)
    assert "leaves the 95% interval" in w.plotItem.titleLabel.text
    assert "leaves" not in allan_plot("white", "deg/s", [follows], GYRO_READOUT).plotItem.titleLabel.text
    assert "model: " in " ".join(label.text for _item, label in w.plotItem.legend.items)


def test_every_figure_is_written_as_png_and_svg(tmp_path: Path) -> None:
    axis = _white_axis(n=50_000)
    paths = allan_figure(tmp_path / "a.png", "t", "deg/s", [axis], GYRO_READOUT)
    assert [p.name for p in paths] == ["a.png", "a.svg"]
    assert paths[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    root = ET.parse(paths[1]).getroot()
    assert root.tag.endswith("svg")
    assert len([e for e in root.iter() if e.tag.endswith("path")]) > 20  # the curves, lines and markers


def _pyqtgraphs_own_svg(item: Any, path: Path) -> None:
    """item as SVG with every path mapped by pyqtgraph itself, point by point (only the Qt >= 6.7 fix applied)."""
    from hilstation.plots import svg

    def normalised_only(node: Any, defs: Any, item: Any, options: Any) -> Any:
        svg.normalise_paths(node)
        return svg._original(node, defs, item, options)

    svg._module.correctCoordinates = normalised_only
    try:
        svg.export_svg(item, path)
    finally:
        svg._module.correctCoordinates = svg._corrected


def test_the_svg_is_byte_for_byte_what_pyqtgraphs_point_by_point_mapping_writes(tmp_path: Path) -> None:
    from hilstation.plots import svg

    # curves with gaps (nan), markers, a legend, a title, log axes, and a figure of several plots (a scene)
    rng = np.random.default_rng(3)
    w = allan_plot("gappy", "deg/s", [_white_axis(n=50_000)], GYRO_READOUT)
    curve = np.cumsum(rng.normal(size=400))
    curve[100:110] = np.nan
    w.plotItem.plot(np.arange(400.0), curve, pen={"color": "#d62728", "width": 2.5}, symbol="o", symbolSize=4)
    # a band between two curves: Qt writes it a group with an empty path, which pyqtgraph skips but whose
    # transform it removes (the thermal figure's rms band was once drawn so)
    import pyqtgraph as pg

    lo, hi = w.plotItem.plot([0.1, 400.0], [-5.0, -5.0]), w.plotItem.plot([0.1, 400.0], [5.0, 5.0])
    w.plotItem.addItem(pg.FillBetweenItem(lo, hi, brush=(100, 100, 100, 80)))
    mapped_here: list[str] = []
    mapped_path = svg._mapped_path

    def counted(d: str, tr: Any) -> str:
        mapped_here.append(d)
        return mapped_path(d, tr)

    for name, item in (("plot", w.plotItem), ("scene", w.plotItem.scene())):
        ours, theirs = tmp_path / f"{name}-ours.svg", tmp_path / f"{name}-theirs.svg"
        svg._mapped_path = counted
        try:
            svg.export_svg(item, ours)
        finally:
            svg._mapped_path = mapped_path
        assert len(mapped_here) > 10, name  # the curves' paths were mapped here, not by pyqtgraph
        mapped_here.clear()
        _pyqtgraphs_own_svg(item, theirs)
        assert ours.read_bytes() == theirs.read_bytes(), name
        assert ours.read_text().count("<path") > 20 and "transform" in ours.read_text()  # text keeps its own


def test_axis_from_a_record_reads_the_stored_curve_and_reported_terms() -> None:
    axis = _white_axis(n=50_000)
    c = axis.curve
    n_value = next(r.value for r in axis.terms if r.name == "N")
    section = {
        "allan": {
            "tau_s": c.tau_s.tolist(),
            "adev": c.adev.tolist(),
            "ci95_lo": c.lo.tolist(),
            "ci95_hi": c.hi.tolist(),
        },
        "allan_terms": {"N": {"value": n_value, "tau_range_s": [0.01, 100.0]}, "B": {"value": None}},
    }
    figures = AccelFigures.from_json(Fields(section, source="test", where="accel.x"))
    assert figures.allan is not None
    rec = axis_from_record("x", figures.allan, figures.allan_terms, TS_S)
    assert [r.name for r in rec.terms] == ["N"]
    assert rec.model_adev is not None
    np.testing.assert_allclose(rec.model_adev, n_value / np.sqrt(c.tau_s))
    assert "N" in rec.model_terms and "record" in rec.model_terms


def _colour_rows(px: np.ndarray, rgb: str) -> np.ndarray:
    return np.nonzero(_near(px, rgb, tol=45).any(axis=1))[0]


def test_figure_4_draws_each_axis_in_its_own_row_and_colour(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    rate = rng.normal(0.0, 0.05, (60_000, 3))
    paths = paper.rate_figure(tmp_path / "fig4.png", rate, TS_S)
    px = _pixels(paths[0])
    h = px.shape[0]
    for k, colour in enumerate(("#d62728", "#2ca02c", "#1f77b4")):
        rows = _colour_rows(px, colour)
        inside = rows[(rows > h * (0.05 + 0.31 * k)) & (rows < h * (0.05 + 0.31 * (k + 1)))]
        assert inside.size > 0.8 * rows.size > 50, colour  # in its row, filling its band
    assert paths[1].suffix == ".svg" and paths[1].stat().st_size > 10_000


def test_figure_6_puts_the_filtered_angle_inside_the_accelerometer_angle(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    n = 30_000
    gyro = np.rint(rng.normal(0.0, 0.7, (n, 3))).astype(np.int64)
    accel = np.rint(rng.normal([0.0, 0.0, 256.0], 3.0, (n, 3))).astype(np.int64)
    paths = paper.angle_figure(tmp_path / "fig6.png", gyro, accel, FilterParams(), "paper b 0.985")
    px = _pixels(paths[0])
    grey, blue = _colour_rows(px, "#999999"), _colour_rows(px, "#1f77b4")
    top = px.shape[0] // 2
    g_top, b_top = grey[grey < top], blue[blue < top]
    # the chain's angle (blue) is narrower than the accelerometer's (grey) and within it
    assert b_top.size and g_top.size and (b_top.max() - b_top.min()) < 0.6 * (g_top.max() - g_top.min())
    assert g_top.min() < b_top.min() and b_top.max() < g_top.max()
