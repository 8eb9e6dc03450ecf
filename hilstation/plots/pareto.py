"""The tuner's trade-off: for the tracking objective, stationary pitch sigma against tracking error, the
front coloured by drift recovery; for the stationary objective, against settling time, coloured by delay."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pyqtgraph as pg

from hilstation.plots.render import plot_widget, save_figure
from hilstation.tune.search import Candidate

_DELAY_COLOURS = ["#1b9e77", "#7570b3", "#d95f02", "#e7298a", "#66a61e", "#e6ab02", "#a6761d"]


def _scatter(w: Any, cands: list[Candidate], x: str, name: str | None, **style: Any) -> Any:
    """Points at (the candidates' x attribute, stationary pitch sigma), no line; returns the plot item."""
    style.setdefault("symbol", "o")
    return w.plot([getattr(c, x) for c in cands], [c.sigma_pitch_deg for c in cands], pen=None, name=name, **style)


def pareto_png(
    path: Path,
    cands: list[Candidate],
    front: list[Candidate],
    winner: Candidate,
    paper: Candidate,
    *,
    max_settling_s: float,
    max_delay_s: float,
    x: str = "settling_s",
) -> None:
    """All combinations (grey), the Pareto front (colours), the paper's configuration and the winner, and the
    settling budget. x: "tracking_deg" (the tracking objective's front, coloured by drift recovery in whole
    seconds) or "settling_s" (the stationary objective's, coloured by delay). Times in s, angles in deg."""
    tracking = x == "tracking_deg"
    front_axes = "tracking, sigma and drift recovery" if tracking else "sigma, settling and delay"
    settling = f"settling &#8804; {max_settling_s:.2f} s (dashed)" if math.isfinite(max_settling_s) else "settling free"
    w = plot_widget(
        f"{len(cands)} combinations, {len(front)} on the Pareto front of {front_axes}; budgets: {settling}, "
        f"delay &#8804; {1000 * max_delay_s:.0f} ms",
        "tracking error on the manoeuvre set (deg)" if tracking else "settling time (s)",
        "stationary pitch sigma (deg)",
    )
    w.addLegend(offset=(-10, 10))
    _scatter(w, cands, x, "all combinations", symbolSize=4, symbolPen=None, symbolBrush=(150, 150, 150, 90))

    def group(c: Candidate) -> int:
        return round(c.settling_s) if tracking else round(1000 * c.delay_s)

    unit = "s drift recovery" if tracking else "ms delay"
    groups = sorted({group(c) for c in front})
    colours = {d: _DELAY_COLOURS[i % len(_DELAY_COLOURS)] for i, d in enumerate(groups)}
    members = {d: [c for c in front if group(c) == d] for d in groups}
    # the largest groups first, so that a small group is drawn on top and every group the legend names shows;
    # the legend keeps the groups' order and gives each one's count
    drawn = {
        d: _scatter(w, members[d], x, None, symbolSize=8, symbolPen=None, symbolBrush=colours[d])
        for d in sorted(groups, key=lambda d: -len(members[d]))
    }
    for d in groups:
        w.plotItem.legend.addItem(drawn[d], f"Pareto front, {d} {unit} ({len(members[d])})")
    for cand, label, symbol, colour in (
        (paper, "paper (b 0.985, 5/5/5/5)", "s", "#000000"),
        (winner, "winner", "star", "#d62728"),
    ):
        where = f"{cand.tracking_deg:.3f} deg tracking, " if tracking else ""
        _scatter(
            w,
            [cand],
            x,
            f"{label}: {cand.sigma_pitch_deg:.4f} deg, {where}{cand.settling_s:.2f} s, {1000 * cand.delay_s:.0f} ms",
            symbol=symbol,
            symbolSize=16,
            symbolPen=pg.mkPen(colour, width=2),
            symbolBrush=None if symbol == "s" else colour,
        )
    if math.isfinite(max_settling_s) and not tracking:
        w.addItem(
            pg.InfiniteLine(
                max_settling_s, angle=90, pen=pg.mkPen("#d62728", width=1, style=pg.QtCore.Qt.PenStyle.DashLine)
            )
        )
    save_figure(w, path)
