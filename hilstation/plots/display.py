"""Whether a window can be shown here, asked without loading Qt (the TUI asks before offering the scope)."""

from __future__ import annotations

import os

from hilstation import plots
from hilstation.errors import UsageError


def display_problem() -> str | None:
    """None when Qt can show a window: a DISPLAY or WAYLAND_DISPLAY, or a QT_QPA_PLATFORM the user chose (the
    tests choose offscreen); otherwise why not, in one line."""
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return None
    if os.environ.get("QT_QPA_PLATFORM") and not plots.OFFSCREEN_BY_DEFAULT:
        return None
    return (
        "no graphical display here (DISPLAY and WAYLAND_DISPLAY are unset): the scope needs one (ssh -X, or a desktop)"
    )


def require_display(what: str = "the scope") -> None:
    """UsageError (one line) when no window can be shown here; what: the window's name in the message."""
    problem = display_problem()
    if problem is not None:
        raise UsageError(problem.replace("the scope", what))
