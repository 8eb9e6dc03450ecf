"""A log that shows its last line keeps showing it when its box changes size: the push log shrinks when the diff
table above it fills, and a log left at its old end would hide the outcome of the push under lines scrolled out."""

from __future__ import annotations

import asyncio

import pytest
from textual.widgets import DataTable, RichLog

from hilstation.bench.progress import Step
from hilstation.tui.app import BenchApp
from hilstation.tui.panes.live import LivePane
from hilstation.tui.panes.push import PushPane
from tests.tui.settle import settled_screenshot
from tests.tui.test_snapshots import PORTS


@pytest.mark.parametrize("tab", ["push", "live"])
def test_a_log_at_its_end_stays_there_when_its_box_shrinks_and_not_when_the_user_scrolled_up(tab: str) -> None:
    seen: dict[str, tuple[float, float]] = {}

    async def scenario() -> None:
        app = BenchApp(None, ports=lambda: PORTS, live_tick_s=3600.0)
        async with app.run_test(size=(80, 40)) as pilot:
            app.action_show_tab(tab)
            await pilot.pause()
            pane = app.query_one(PushPane) if tab == "push" else app.query_one(LivePane)
            log = pane.query_one(RichLog)
            for i in range(40):
                if isinstance(pane, PushPane):
                    pane._show_step(Step("push", f"line {i}", None, {}, lasting=True))
                else:
                    log.write(f"line {i}")
            await settled_screenshot(app, pilot)
            seen["before"] = (log.scroll_y, log.max_scroll_y)
            log.styles.max_height = log.size.height - 6  # the box shrinks (the diff table filled, the window shrank)
            await settled_screenshot(app, pilot)
            seen["shrunk"] = (log.scroll_y, log.max_scroll_y)
            log.scroll_home(animate=False)  # the user scrolls up to read: the log leaves them there
            log.release_anchor()
            await settled_screenshot(app, pilot)
            log.styles.max_height = log.size.height - 2
            await settled_screenshot(app, pilot)
            seen["read"] = (log.scroll_y, log.max_scroll_y)
            assert app.query(DataTable)  # the app is whole
            await pilot.press("q")

    asyncio.run(scenario())
    before, shrunk, read = seen["before"], seen["shrunk"], seen["read"]
    assert before[0] == before[1] > 0, before
    assert shrunk[1] > before[1] and shrunk[0] == shrunk[1], shrunk
    assert read[0] == 0 < read[1], read
