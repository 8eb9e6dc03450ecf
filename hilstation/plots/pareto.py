"""The tuner's trade-off: stationary pitch sigma against settling time, coloured by pre-filter delay."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pyqtgraph as pg

from hilstation.plots.render import plot_widget, save_png
from hilstation.tune.search import Candidate

_DELAY_COLOURS = ["#1b9e77", "#7570b3", "#d95f02", "#e7298a", "#66a61e", "#e6ab02", "#a6761d"]


def _scatter(w: Any, cands: list[Candidate], name: str, **style: Any) -> None:
    """Points at (settling time, stationary pitch sigma), no line."""
    style.setdefault("symbol", "o")
    w.plot([c.settling_s for c in cands], [c.sigma_pitch_deg for c in cands], pen=None, name=name, **style)


def pareto_png(
    path: Path,
    cands: list[Candidate],
    front: list[Candidate],
    winner: Candidate,
    paper: Candidate,
    *,
    max_settling_s: float,
    max_delay_s: float,
) -> None:
    """All combinations (grey), the Pareto front by delay (colours), the paper's configuration and the winner,
    and the settling budget. Settling time in s, sigma in deg, delay in ms."""
    settling = f"settling &#8804; {max_settling_s:.2f} s (dashed)" if math.isfinite(max_settling_s) else "settling free"
    w = plot_widget(
        f"{len(cands)} combinations, {len(front)} on the Pareto front; budgets: {settling}, delay &#8804; "
        f"{1000 * max_delay_s:.0f} ms",
        "settling time (s)",
        "stationary pitch sigma (deg)",
    )
    w.addLegend(offset=(-10, 10))
    _scatter(w, cands, "all combinations", symbolSize=4, symbolPen=None, symbolBrush=(150, 150, 150, 90))
    delays = sorted({round(1000 * c.delay_s) for c in front})
    for i, d in enumerate(delays):
        members = [c for c in front if round(1000 * c.delay_s) == d]
        colour = _DELAY_COLOURS[i % len(_DELAY_COLOURS)]
        _scatter(w, members, f"Pareto front, delay {d} ms", symbolSize=8, symbolPen=None, symbolBrush=colour)
    for cand, label, symbol, colour in (
        (paper, "paper (b 0.985, 5/5/5/5)", "s", "#000000"),
        (winner, "winner", "star", "#d62728"),
    ):
        _scatter(
            w,
            [cand],
            f"{label}: {cand.sigma_pitch_deg:.4f} deg, {cand.settling_s:.2f} s, {1000 * cand.delay_s:.0f} ms",
            symbol=symbol,
            symbolSize=16,
            symbolPen=pg.mkPen(colour, width=2),
            symbolBrush=None if symbol == "s" else colour,
        )
    if math.isfinite(max_settling_s):
        w.addItem(
            pg.InfiniteLine(
                max_settling_s, angle=90, pen=pg.mkPen("#d62728", width=1, style=pg.QtCore.Qt.PenStyle.DashLine)
            )
        )
    save_png(w, path)
