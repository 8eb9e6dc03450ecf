"""Driving the TUI headless with Textual's pilot: waiting for what the screen shows, never a fixed sleep."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable

from textual.widgets import DataTable, Static

from hilstation.tui.app import BenchApp
from hilstation.tui.panes.confirm import Confirm


async def until(
    check: Callable[[], object], timeout_s: float = 30.0, what: str = "the TUI", app: BenchApp | None = None
) -> None:
    """Let the app run until check() is true (polled every 50 ms), or fail after timeout_s (saying what the
    app's message line shows, when given the app)."""
    deadline = time.monotonic() + timeout_s
    while not check():
        if time.monotonic() > deadline:
            shown = f"; the message line says {message(app)!r}" if app is not None else ""
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}{shown}")
        await asyncio.sleep(0.05)


async def confirm(app: BenchApp, pilot: object) -> None:
    """Answer y to the confirmation the last key opened, once it is on screen."""
    await until(lambda: isinstance(app.screen, Confirm), 10, "the confirmation", app)
    await pilot.press("y")  # type: ignore[attr-defined]


def text(app: BenchApp, selector: str) -> str:
    """What a Static shows, as plain text."""
    return str(app.query_one(selector, Static).render())


def message(app: BenchApp) -> str:
    return text(app, "#message")


def rows(app: BenchApp, selector: str) -> list[list[str]]:
    table = app.query_one(selector, DataTable)
    return [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]


def idle(app: BenchApp) -> bool:
    return app.job is None


def connected(app: BenchApp) -> bool:
    return app.link is not None and app.link.alive and app.link.streaming and app.job is None
