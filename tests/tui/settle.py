"""Waiting for a screen to be still before it is looked at (a snapshot, a check of what is clipped)."""

from __future__ import annotations

import time
from typing import Any

from textual.pilot import Pilot
from textual.widgets import RichLog

from hilstation.tui.app import BenchApp


def _logs_not_at_end(app: BenchApp) -> list[str]:
    """The logs of the tab on screen that have not yet rendered what was written to them or, where they follow
    their end (anchored, and the user has not scrolled away), not scrolled there: RichLog renders a write once it
    knows its size, and scrolls after the next refresh, both messages away."""
    return [
        f"#{log.id}: {len(log._deferred_renders)} writes to render, at line {log.scroll_y} of {log.max_scroll_y}"
        for log in (app.active_pane.query(RichLog) if app.active_pane is not None else ())
        if log._deferred_renders or (following(log) and log.scroll_y < log.max_scroll_y)
    ]


def following(log: RichLog) -> bool:
    """The log is anchored to its end and the user has not scrolled away from it (Widget.anchor)."""
    return log.is_anchored and not log._anchor_released


async def settled_screenshot(app: BenchApp, pilot: Pilot[Any], title: str | None = None) -> str:
    """The screen once nothing on it is still to change: its logs at their ends and the same picture twice running.
    A count of pauses is not that: on a busy machine a log's scroll came after the picture (a log at its top).
    The deadline bounds a hang; it is not what decides a pass."""
    deadline = time.monotonic() + 60.0
    previous = None
    while True:
        await pilot.pause()
        shot = app.export_screenshot(title=title)
        moving = _logs_not_at_end(app)
        if shot == previous and not moving:
            return shot
        if time.monotonic() > deadline:
            raise AssertionError(f"the screen kept changing for 60 s: {'; '.join(moving) or 'its picture'}")
        previous = shot
