"""Driving the TUI headless with Textual's pilot: waiting for what the screen shows, never a fixed sleep."""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable

from textual.widgets import DataTable, Static

from hilstation.tui.app import BenchApp


async def until(check: Callable[[], object], timeout_s: float = 30.0, what: str = "the TUI") -> None:
    """Let the app run until check() is true (polled every 50 ms), or fail after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while not check():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        await asyncio.sleep(0.05)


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
