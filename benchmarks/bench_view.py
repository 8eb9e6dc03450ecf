#!/usr/bin/env python3
"""Redraw time of the capture browser on an hour (360,000 points in each of its 9 traces): pyqtgraph's peak
downsampling with clip-to-view (what `hilstation view` uses) against drawing every point (the baseline),
measured in the same run, zoomed out (the whole hour) and zoomed in (10 s). A redraw is one render of the
window into an image, as a screen update would be. Medians of several runs; the ratio is the figure.

    .venv/bin/python benchmarks/bench_view.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import hilstation.plots  # noqa: F401, I001 (Qt offscreen without a display, before Qt loads)
import pyqtgraph as pg

from benchmarks.timing import median
from hilstation.bench.view import CaptureView
from hilstation.log.events import EventMark
from hilstation.plots.viewer import ViewerWindow


def hour(n: int) -> CaptureView:
    rng = np.random.default_rng(5)
    t = np.arange(n) * 0.01
    gyro = rng.normal(0, 0.05, (n, 3))
    accel = rng.normal([0, 0, 1], 0.01, (n, 3))
    temp = 30 + np.cumsum(rng.normal(0, 0.001, n))
    marks = (EventMark(600.0, "gap", "gap of 3"),)
    return CaptureView(Path("hour.mcap"), "bench", 0.01, t, gyro, accel, gyro[:, 0], gyro[:, 1], temp, marks, 0, None)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="ten minutes instead of an hour")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    app = pg.mkQApp("bench")
    n = 60_000 if args.quick else 360_000
    view = hour(n)
    windows = {}
    for name, fast in (("downsampled, clipped", True), ("every point (baseline)", False)):
        w = ViewerWindow(view)
        w.resize(1400, 1000)
        if not fast:
            for plot in w.time_plots:
                plot.setDownsampling(auto=False, ds=1)
                plot.setClipToView(False)
        w.show()
        app.processEvents()
        windows[name] = w
    print(f"capture browser, {n:,} points a trace, {len(windows['downsampled, clipped'].curves)} traces")
    for zoom, span in (("whole capture", None), ("10 s", (1000.0, 1010.0) if not args.quick else (100.0, 110.0))):
        times = {}
        for name, w in windows.items():
            if span is None:
                w.time_plots[0].setXRange(float(view.t_s[0]), float(view.t_s[-1]), padding=0)
            else:
                w.time_plots[0].setXRange(*span, padding=0)
            app.processEvents()

            def redraw(w: ViewerWindow = w) -> None:
                for c in w.curves:  # a zoom re-runs the downsampling: make every redraw do it
                    c.xDisp = c.yDisp = None
                    c.updateItems(styleUpdate=False)
                w.grab()

            times[name] = median(redraw, args.repeats)
        base = times["every point (baseline)"]
        for name, t in times.items():
            print(f"  {zoom:<14} {name:<24} {1000 * t:8.1f} ms   ratio {base / t:6.2f}x")


if __name__ == "__main__":
    main()
