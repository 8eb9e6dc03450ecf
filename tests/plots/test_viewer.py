"""The capture browser offscreen: every sample on its traces, downsampled to the screen when zoomed out and
all of them when zoomed in, the events marked, the region's Allan deviation that of the span; the CLI."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hilstation.bench.view import CaptureView, load_view
from hilstation.calib.allan import allan_curves
from hilstation.log.events import EventMark
from tests.sample_logs import PAPER_10MIN

FAULTS = PAPER_10MIN.parent / "paper-faults.mcap"


def _hour() -> CaptureView:
    n = 360_000
    rng = np.random.default_rng(5)
    t = np.arange(n) * 0.01
    gyro = rng.normal(0, 0.05, (n, 3))
    accel = rng.normal([0, 0, 1], 0.01, (n, 3))
    marks = (EventMark(600.0, "gap", "gap of 3"), EventMark(1800.0, "param_change", "parameters (generation 2)"))
    return CaptureView(
        Path("hour.mcap"), "synthetic", 0.01, t, gyro, accel, gyro[:, 0], gyro[:, 1], None, marks, 3, None
    )


@pytest.fixture(scope="module")
def app() -> object:
    import pyqtgraph as pg

    import hilstation.plots  # noqa: F401 (Qt offscreen without a display, before the application exists)

    return pg.mkQApp("test")


def test_an_hour_is_every_point_zoomed_in_and_downsampled_zoomed_out(app: object) -> None:
    from hilstation.plots.viewer import ViewerWindow

    view = _hour()
    w = ViewerWindow(view)
    w.resize(1400, 1000)
    w.show()
    app.processEvents()  # type: ignore[attr-defined]
    curve = w.curves[0]
    assert curve.xData.size == 360_000  # every sample is in the trace
    for plot in w.time_plots:
        assert plot.clipToViewMode() and plot.downsampleMode()[1]  # clip to view, automatic downsampling
    shown_all = curve.getData()[0].size
    assert shown_all < 20_000  # zoomed out: a few points a pixel column, not 360,000
    w.time_plots[0].setXRange(1000.0, 1010.0, padding=0)
    app.processEvents()  # type: ignore[attr-defined]
    x_in = curve.getData()[0]
    inside = x_in[(x_in >= 1000.0) & (x_in <= 1010.0)]
    assert inside.size >= 1000  # zoomed in to 10 s: all 1,001 samples of it
    # the events: one line a plot each, labelled in the top plot except the gaps
    assert len(w.event_lines) == len(view.marks) * len(w.time_plots)
    assert [line.value() for line in w.event_lines[:2]] == [600.0, 1800.0]


def test_the_region_shows_the_allan_deviation_of_its_span(app: object) -> None:
    from hilstation.plots.viewer import ViewerWindow

    view = load_view(FAULTS)
    assert {m.kind for m in view.marks} >= {"gap", "outage_start", "outage_end", "device_restart"}
    w = ViewerWindow(view)
    w.select(70.0, 110.0)
    start, stop = view.span(70.0, 110.0)
    assert all(region.getRegion() == (70.0, 110.0) for region in w.regions)  # linked across the plots
    expected = allan_curves(view.gyro_dps[start:stop], view.ts_s)
    for k in range(3):
        x, y = w.allan_curves[k].xData, w.allan_curves[k].yData
        np.testing.assert_allclose(x, expected[k].tau_s)
        np.testing.assert_allclose(y, expected[k].adev)
    assert f"({stop - start:,} samples)" in w.status.text()
    w.select(10.0, 10.05)  # a span too short: no curve, and the status says why
    assert w.allan_curves[0].xData is None or len(w.allan_curves[0].xData) == 0
    assert "too short" in w.status.text()


@pytest.mark.slow
def test_the_cli_view_opens_a_capture_and_refuses_without_a_display(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    picture = tmp_path / "view.png"
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", "view", str(FAULTS), "--duration", "1s", "--picture", str(picture),
         "--select", "50:150"],
        capture_output=True, text=True, timeout=120, env={**env, "QT_QPA_PLATFORM": "offscreen"}, check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    png = picture.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", png[16:24]) == (1400, 1000)
    env.pop("QT_QPA_PLATFORM", None)
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", "view", str(FAULTS)], capture_output=True, text=True, timeout=60,
        env=env, check=False,
    )  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "the viewer needs one" in proc.stderr
    bad = subprocess.run(
        [sys.executable, "-m", "hilstation", "view", str(tmp_path / "missing.mcap")], capture_output=True, text=True,
        timeout=60, env={**env, "QT_QPA_PLATFORM": "offscreen"}, check=False,
    )  # fmt: skip
    assert bad.returncode != 0 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr
