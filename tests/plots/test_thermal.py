"""The thermal calibration's figure (plots/thermal.py), drawn from a record's thermal section: the bins' means and
the fitted midline, what the compensation leaves (each bin less the fit, computed here on its own from the
record's coefficients) at the same scale, read back from the plot items and from the PNG's pixels; PNG and SVG of
each sensor; `calibrate --thermal --plot` writes them."""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pyqtgraph as pg
import pytest

from hilstation.calib.record_thermal import ThermalSection
from hilstation.plots.thermal import HEATING_COLOUR, SIZE, Sensor, thermal_figures, thermal_plot
from tests.conftest import hilstation
from tests.plots.thermal_data import chamber_section, write_chamber_capture

pytestmark = pytest.mark.xdist_group("thermal-figure")  # one worker: the chamber's fit made once


@pytest.fixture(scope="module")
def section() -> ThermalSection:
    return chamber_section()


def _left_by_hand(section: ThermalSection, sensor: Sensor) -> np.ndarray:
    """Each bin's mean less at_ref + c1 d + c2 d^2 + c3 d^3 (d = T - T_ref), (M, 3), from the record alone."""
    axes = (section.gyro if sensor is Sensor.GYRO else section.accel).axes
    means = np.array(section.bins.gyro_dps if sensor is Sensor.GYRO else section.bins.accel_g)
    d = np.array(section.bins.temp_degc) - section.t_ref_degc
    fit = np.column_stack([np.polyval([*a.coeffs[::-1], a.at_ref], d) for a in axes])
    return np.asarray(means - fit)


def _markers(plot: Any) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The plot's heating (triangle up) and cooling (triangle down) markers: symbol -> (x, y)."""
    out = {}
    for item in plot.listDataItems():
        symbol = item.opts.get("symbol")
        if symbol in ("t1", "t"):
            x, y = item.getData()
            out[symbol] = (np.asarray(x), np.asarray(y))
    return out


@pytest.mark.parametrize("sensor", list(Sensor), ids=[s.value for s in Sensor])
def test_the_compensated_panel_holds_each_bin_less_the_records_fit_at_the_raw_panels_scale(
    section: ThermalSection, sensor: Sensor
) -> None:
    left = _left_by_hand(section, sensor)
    heating = np.array(section.bins.heating)
    temp = np.array(section.bins.temp_degc)
    means = np.array(section.bins.gyro_dps if sensor is Sensor.GYRO else section.bins.accel_g)
    axes = (section.gyro if sensor is Sensor.GYRO else section.accel).axes
    layout, plots = thermal_plot(section, sensor)
    layout.show()  # laid out as save_figure lays it out (offscreen: nothing appears)
    pg.mkQApp().processEvents()
    assert len(plots) == 3
    for j, (top, bottom) in enumerate(plots):
        raw, comp = _markers(top), _markers(bottom)
        for symbol, mask in (("t1", heating), ("t", ~heating)):
            np.testing.assert_allclose(raw[symbol][0], temp[mask])
            np.testing.assert_allclose(raw[symbol][1], means[mask, j])
            np.testing.assert_allclose(comp[symbol][0], temp[mask])
            np.testing.assert_allclose(comp[symbol][1], left[mask, j], rtol=0, atol=1e-12)
        # what the figure shows as left is what the fit left: the record's rms and largest |.| of it
        assert np.sqrt(np.mean(left[:, j] ** 2)) == pytest.approx(axes[j].residual_rms, rel=1e-9)
        assert np.abs(left[:, j]).max() == pytest.approx(axes[j].residual_max, rel=1e-9)
        # the compensated bins lie about 0, a tenth of the swing, on a panel as tall in the unit as the raw one's
        assert axes[j].residual_max < 0.15 * axes[j].raw_p2p
        (x0, x1), (t0, t1) = top.vb.viewRange()[1], bottom.vb.viewRange()[1]
        assert t1 - t0 == pytest.approx(x1 - x0, rel=1e-9) and t0 == pytest.approx(-t1)
        (u0, u1), (v0, v1) = top.vb.viewRange()[0], bottom.vb.viewRange()[0]
        assert (u0, u1) == pytest.approx((v0, v1)) and u0 < section.t_min_degc and section.t_max_degc < u1
        # and the two panels' temperature axes stand one above the other, pixel for pixel
        assert top.vb.sceneBoundingRect().left() == pytest.approx(bottom.vb.sceneBoundingRect().left(), abs=0.5)
        assert top.vb.sceneBoundingRect().width() == pytest.approx(bottom.vb.sceneBoundingRect().width(), abs=0.5)
        assert x0 <= means[:, j].min() and means[:, j].max() <= x1


def _pixels(path: Path) -> np.ndarray:
    """The PNG as an (H, W, 3) uint8 array."""
    from PySide6.QtGui import QImage

    image = QImage(str(path)).convertToFormat(QImage.Format.Format_RGB888)
    h, w, stride = image.height(), image.width(), image.bytesPerLine()
    return np.frombuffer(bytes(image.constBits()), dtype=np.uint8).reshape(h, stride)[:, : 3 * w].reshape(h, w, 3)


def test_the_figures_are_pngs_of_their_size_with_svg_and_the_reduction_shows(
    section: ThermalSection, tmp_path: Path
) -> None:
    figures = thermal_figures(tmp_path, section)
    assert [(f.png.name, f.svg.name) for f in figures] == [
        ("thermal-gyro.png", "thermal-gyro.svg"),
        ("thermal-accel.png", "thermal-accel.svg"),
    ]
    assert "gyro" in figures[0].title and "accelerometer" in figures[1].title
    for f in figures:
        head = f.png.read_bytes()[:24]
        assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
        assert struct.unpack(">II", head[16:24]) == SIZE
        root = ET.parse(f.svg).getroot()
        assert root.tag.endswith("svg") and len([e for e in root.iter() if e.tag.endswith("path")]) > 100
        # the heating markers (red): spread over the raw panels' height, a thin line about the middle below (in the
        # y and z columns: x's compensated panel holds the legend, a red marker among its lines)
        px = _pixels(f.png)[:, SIZE[0] // 3 + 20 :]
        target = np.array([int(HEATING_COLOUR[i : i + 2], 16) for i in (1, 3, 5)])
        red = np.all(np.abs(px.astype(int) - target) <= 40, axis=2)
        h = px.shape[0]
        top_rows = np.nonzero(red[: h // 2].any(axis=1))[0]
        bottom_rows = np.nonzero(red[h // 2 :].any(axis=1))[0]
        assert top_rows.size and bottom_rows.size
        top_spread, bottom_spread = np.ptp(top_rows), np.ptp(bottom_rows)
        assert bottom_spread < 0.3 * top_spread, (f.png.name, top_spread, bottom_spread)


def test_a_run_that_is_not_enough_is_drawn_and_says_so(tmp_path: Path) -> None:
    short = chamber_section(hi_degc=12.0, cool=False)
    assert not short.enough and all(short.bins.heating)
    layout, plots = thermal_plot(short, Sensor.GYRO)
    assert "not enough" in layout.getItem(0, 0).text
    top, bottom = plots[0]
    assert set(_markers(top)) == {"t1"} and set(_markers(bottom)) == {"t1"}  # heating only: no cooling markers
    assert "not enough" not in thermal_plot(chamber_section(), Sensor.GYRO)[0].getItem(0, 0).text
    paths = [p for f in thermal_figures(tmp_path, short) for p in (f.png, f.svg)]
    assert all(p.stat().st_size > 10_000 for p in paths)


@pytest.mark.slow
def test_calibrate_thermal_plot_writes_the_thermal_figures_beside_the_others(tmp_path: Path) -> None:
    capture = write_chamber_capture(tmp_path / "chamber.mcap")
    plain = hilstation("calibrate", str(capture), "--out", str(tmp_path / "plain.json"), "--plot", str(tmp_path / "a"))
    assert plain.returncode == 0, plain.stderr
    assert not list((tmp_path / "a").glob("thermal-*"))  # without --thermal: no thermal figures
    proc = hilstation(
        "calibrate", str(capture), "--thermal", "--out", str(tmp_path / "r.json"), "--plot", str(tmp_path / "b")
    )
    assert proc.returncode == 0, proc.stderr
    names = {p.name for p in (tmp_path / "b").iterdir()}
    assert {"thermal-gyro.png", "thermal-gyro.svg", "thermal-accel.png", "thermal-accel.svg"} <= names
    assert {"allan-gyro.png", "fig6-angles.png"} <= names  # figure 6 drawn with the compensation the record turns on
    assert "thermal-gyro.png" in proc.stdout
    head = (tmp_path / "b" / "thermal-accel.png").read_bytes()[:24]
    assert struct.unpack(">II", head[16:24]) == SIZE


def test_figure_6_of_a_chain_with_thermal_compensation_on_is_drawn_with_or_without_the_temperature(
    tmp_path: Path,
) -> None:
    """The record's parameters turn the compensation on: the chain needs the die temperature (it raised without
    one); with the capture's it compensates, without (an imported log) it is drawn with it off."""
    from hilstation.filters import FilterParams, run_chain
    from hilstation.filters.params import ThermalParams
    from hilstation.plots import paper

    rng = np.random.default_rng(4)
    n = 6_000
    temp = np.linspace(10.0, 40.0, n)
    gyro = np.rint(rng.normal(0.0, 0.7, (n, 3))).astype(np.int64)
    accel = np.rint(rng.normal([0.0, 0.0, 256.0], 3.0, (n, 3))).astype(np.int64)
    on = ThermalParams(
        enable=True, t_ref_c=25.0, t_min_c=10.0, t_max_c=40.0, accel_c=((1e-3, 0, 0), (0, 0, 0), (0, 0, 0))
    )
    params = FilterParams(thermal=on)
    with pytest.raises(ValueError, match="die temperature"):
        run_chain(params, gyro, accel)
    for name, t in (("with", temp), ("without", None)):
        png, svg = paper.angle_figure(tmp_path / f"fig6-{name}.png", gyro, accel, params, "thermal on", temp_degc=t)
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and svg.stat().st_size > 10_000
