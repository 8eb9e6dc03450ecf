"""Clean ticks for logarithmic axes: every decade labelled the same way (0.01, 0.1, 1, 10, 100; 1e-5 beyond
four decades from 1), 2..9 of each decade as unlabelled minor ticks. pyqtgraph's own log ticks label minor ticks
when a range is short (0.009, 0.008, ...) and mix 1 with 10^1."""

from __future__ import annotations

import math
from typing import Any


def decade_label(exponent: int) -> str:
    """The label of 10**exponent: plain within four decades of 1, else 1eN."""
    return f"{10.0**exponent:g}" if -4 <= exponent <= 4 else f"1e{exponent}"


def log_ticks(low: float, high: float) -> list[list[tuple[float, str]]]:
    """pyqtgraph tick levels for a log axis spanning [low, high] (values, > 0): the decades labelled, the minor
    ticks unlabelled; positions in log10 of the value, as a log-mode axis places them."""
    lo_e = math.floor(math.log10(low))
    hi_e = math.ceil(math.log10(high))
    major = [(float(e), decade_label(e)) for e in range(lo_e, hi_e + 1)]
    minor = [(math.log10(m * 10.0**e), "") for e in range(lo_e, hi_e + 1) for m in range(2, 10)]
    return [major, minor]


def set_log_axes(
    plot: Any, x: tuple[float, float] | None, y: tuple[float, float] | None, padding: float = 0.02
) -> None:
    """Log mode with clean ticks and the view on [low, high] for each axis given (values > 0); an axis given as
    None stays linear."""
    plot.setLogMode(x=x is not None, y=y is not None)
    if x is not None:
        plot.getAxis("bottom").setTicks(log_ticks(*x))
        plot.setXRange(math.log10(x[0]), math.log10(x[1]), padding=padding)
    if y is not None:
        plot.getAxis("left").setTicks(log_ticks(*y))
        plot.setYRange(math.log10(y[0]), math.log10(y[1]), padding=padding)
