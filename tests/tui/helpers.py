"""Driving the TUI headless with Textual's pilot: waiting for what the screen shows, never a fixed sleep."""

from __future__ import annotations

import asyncio
import re
import time
import unicodedata
from collections.abc import Callable

from textual import events
from textual.keys import REPLACED_KEYS, _character_to_key, _get_unicode_name_from_key
from textual.pilot import Pilot
from textual.widgets import DataTable, RichLog, Static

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


async def press(pilot: Pilot[object], *keys: str) -> None:
    """Press keys as pilot.press does, each handled by the screen before the next is sent, without its two
    waits per key for the process to go idle: an app a streaming board keeps busy never is, so each wait
    runs to its one-second limit (textual 8.2, App._press_keys)."""
    app = pilot.app
    driver = app._driver
    assert driver is not None
    for pressed in keys:
        key = _character_to_key(pressed) if len(pressed) == 1 and not pressed.isalnum() else pressed
        try:
            char: str | None = unicodedata.lookup(_get_unicode_name_from_key(REPLACED_KEYS.get(key, key)))
        except KeyError:
            char = key if len(key) == 1 else None
        event = events.Key(key, char)
        event.set_sender(app)
        driver.send_message(event)
        if key == "q":
            # quits: wait for the app to take it (run_test must not tear the screens down under a queued key,
            # and Textual's own press can wait forever on the animator of an app that is closing)
            focused = app.screen.focused
            await until(lambda: app.return_code is not None, 30, f"the app to quit (q pressed with {focused} focused)")
            continue
        # twice: the app forwards a key to the focused widget, whose handling is queued behind the first wait
        await pilot._wait_for_screen()
        await pilot._wait_for_screen()


async def confirm(app: BenchApp, pilot: object) -> None:
    """Answer y to the confirmation the last key opened, once it is on screen."""
    await until(lambda: isinstance(app.screen, Confirm), 10, "the confirmation", app)
    await press(pilot, "y")  # type: ignore[arg-type]


def text(app: BenchApp, selector: str) -> str:
    """What a Static shows, as plain text."""
    return str(app.query_one(selector, Static).render())


def log_text(app: BenchApp, selector: str) -> str:
    """What a RichLog holds, as plain text with its wrapping undone (no whitespace at all): a line is wrapped at
    the log's width when it is written (narrower once the log has a scroll bar), so where a wrap falls depends on
    the text's length (a temporary path's, say) and must not decide a test. Strip.text, never str(strip): that
    is its repr."""
    lines = app.query_one(selector, RichLog).lines
    return re.sub(r"\s+", "", "".join(line.text for line in lines))


def message(app: BenchApp) -> str:
    return text(app, "#message")


def rows(app: BenchApp, selector: str) -> list[list[str]]:
    table = app.query_one(selector, DataTable)
    return [[str(c) for c in table.get_row_at(i)] for i in range(table.row_count)]


def idle(app: BenchApp) -> bool:
    return app.job is None


def connected(app: BenchApp) -> bool:
    return app.link is not None and app.link.alive and app.link.streaming and app.job is None
