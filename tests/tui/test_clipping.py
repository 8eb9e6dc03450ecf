"""Nothing on any tab is clipped, at 120x40 and at 80x24 (docs/tui.md): each widget's content fits the region it
is given. The tabs are in the snapshots' states (tests/tui/test_snapshots.py), and in the states a user reaches
(a failed tune, a recording under way, a long capture path)."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest
from rich.cells import cell_len
from textual.geometry import Size
from textual.widget import Widget
from textual.widgets import DataTable, Footer, Input, Label, RichLog, Static
from textual.widgets._footer import FooterKey

from hilstation.tui.app import BenchApp
from tests.tui.settle import settled_screenshot
from tests.tui.test_snapshots import DEVICE, PORTS, SCREENS, SIZES, _in_tmp  # noqa: F401 (the fixture)

pytestmark = pytest.mark.slow  # every state at both sizes, each a whole app started, its tab shown, hidden, shown


def clipped(app: BenchApp) -> list[str]:
    """Every widget shown whose content does not fit its region: a text field's placeholder, a label or a line of
    text cut at its right edge or below its last line, a table wider than its box, a footer key off the screen."""
    found: list[str] = []
    screen = app.screen
    width = screen.size.width
    keys = [k for k in screen.query(FooterKey) if k.display]
    palette = [k for k in keys if k.has_class("-command-palette")]
    right = min([width, *(k.region.x for k in palette)])  # the palette's key is docked over the others' right end
    found += [
        f"footer key {k.key_display} {k.description!r} cut at column {right}"
        for k in keys
        if k not in palette and (k.region.right > right or not k.is_on_screen)
    ]
    for w in screen.walk_children(Widget):
        if isinstance(w, FooterKey):
            continue
        if not w.display or not w.is_on_screen or w.region.area == 0:
            continue
        name = f"{type(w).__name__}#{w.id}" if w.id else type(w).__name__
        box = w.content_region
        if isinstance(w, Input):
            shown = w.value or w.placeholder
            if not w.value and cell_len(shown) + 1 > box.width:  # + the cursor
                found.append(f"{name}: placeholder {shown!r} in {box.width} cells")
        elif isinstance(w, RichLog):
            if w.virtual_size.width > w.scrollable_content_region.width:
                found.append(f"{name}: lines {w.virtual_size.width} wide in {w.scrollable_content_region.width}")
        elif isinstance(w, DataTable):
            if w.virtual_size.width > w.scrollable_content_region.width:
                found.append(f"{name}: {w.virtual_size.width} columns wide in {w.scrollable_content_region.width}")
        elif isinstance(w, (Static, Label)) and not isinstance(w, Footer):
            if box.width <= 0:
                continue
            need_h = w.get_content_height(Size(box.width, box.height), screen.size, box.width)
            # what the containers leave of it: a line below a one-line row is not shown (in a scrolling view, the
            # rest is a scroll away)
            scrolls = any(a.is_scrollable and a.allow_vertical_scroll for a in w.ancestors if isinstance(a, Widget))
            shown_h = box.height if scrolls else box.intersection(screen.find_widget(w).clip).height
            if need_h > shown_h:
                found.append(f"{name}: {need_h} lines of text in {shown_h}: {str(w.render())[:60]!r}")
            elif w.styles.text_wrap != "wrap" or type(w) is Label:
                need_w = w.get_content_width(Size(box.width, box.height), screen.size)
                if need_w > box.width:
                    found.append(f"{name}: {need_w} cells of text in {box.width}: {str(w.render())[:60]!r}")
    return found


TABS = ("connect", "live", "capture", "calibrate", "thermal", "tumble", "tune", "push", "params")
LONG = "captures/" + "a-long-folder-name/" * 3 + "0123456789abcdef-20261215T120000Z.mcap"


def _tune_failed(app: BenchApp) -> None:
    from hilstation.errors import UsageError
    from hilstation.tui.panes.tune import TunePane

    app.query_one(TunePane)._failed(
        UsageError(f"{LONG} holds 2999 samples (30.0 s); tuning wants at least a minute of device time")
    )


def _calibrate_failed(app: BenchApp) -> None:
    from hilstation.errors import UsageError
    from hilstation.tui.panes.calibrate import CalibratePane

    app.query_one(CalibratePane)._failed(
        UsageError(f"{LONG}: the record is 12.0 s long; stationary figures need at least 30 s (an hour for BI)")
    )


def _recording(app: BenchApp) -> None:
    from hilstation.tui.panes.capture import CapturePane

    SCREENS["capture"][1](app)  # type: ignore[misc]
    pane = app.query_one(CapturePane)
    pane.recording = Path(LONG)
    app.say(f"saved {LONG} (complete); 4 Calibrate, 5 Thermal, 7 Tune use it")


def _thermal_failed(app: BenchApp) -> None:
    from hilstation.errors import UsageError
    from hilstation.tui.panes.thermal import ThermalPane

    app.query_one(ThermalPane)._failed(
        UsageError(
            f"{LONG}: the still samples' temperature covered 30.80 .. 31.48 degC: 3 bins of 0.25 degC with 2 s of "
            "samples each, fewer than the 8 a thermal fit needs; warm the board, still, through 10 degC or more"
        )
    )


def _thermal_recording(app: BenchApp) -> None:
    """A chamber run recorded, its watch enough and past ArduPilot's end (the longest lines the watch has)."""
    from hilstation.bench.progress import Step
    from hilstation.tui.panes.thermal import ThermalPane
    from tests.bench.thermal_run import chamber

    pane = app.query_one(ThermalPane)
    run = chamber([(0.0, 5.0), (1500.0, 45.0), (1800.0, 45.0), (3300.0, 5.0)])
    pane.watcher.add(run.time_s, run.temp_degc, run.gyro_dps, run.accel_g)
    pane.recording = Path(LONG)
    figures = {"device_s": 3300.0, "duration_s": 3600.0, "lost": 12_345, "connected": False}
    pane._show_progress(Step("record", "", 3300 / 3600, figures))
    pane.show_watch(pane.watcher.state())


def _connected(app: BenchApp) -> None:
    app.query_one("#device", Static).update(
        f"{DEVICE}  schema 0xA23D40C2  on sim://a-bench-board?profile=paper&seed=2&speed=10&flash=none"
    )


def _many_ports(app: BenchApp) -> None:
    """More ports than the list shows at 80x24: a scroll bar takes its columns."""
    from hilstation.bench.ports import PortChoice
    from hilstation.tui.panes.connect import ConnectPane

    more = [PortChoice(f"/dev/ttyUSB{i}", "serial", "CP2102 USB to UART", "10c4:ea60", "0001", "") for i in range(4)]
    long_url = "sim://a-bench-board-used-before?profile=paper&seed=2&speed=10&flash=none&motion=tumble:dwell=12"
    more.append(PortChoice(long_url, "recent", "used before"))
    app.list_ports = lambda: [*more, *PORTS]
    app.query_one(ConnectPane).rescan()


STATES = {
    **SCREENS,
    "connect-many-ports": ("connect", _many_ports),
    "tune-failed": ("tune", _tune_failed),
    "calibrate-failed": ("calibrate", _calibrate_failed),
    "recording": ("capture", _recording),
    "thermal-empty": ("thermal", None),
    "thermal-failed": ("thermal", _thermal_failed),
    "thermal-recording": ("thermal", _thermal_recording),
    **{f"{tab}-connected": (tab, _connected) for tab in ("connect", "live", "params")},
}


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("screen", list(STATES))
def test_nothing_is_clipped(screen: str, size: tuple[int, int]) -> None:
    tab, setup = STATES[screen]
    found: list[str] = []

    async def scenario() -> None:
        app = BenchApp(None, ports=lambda: PORTS, live_tick_s=3600.0)
        async with app.run_test(size=size) as pilot:
            app.query_one("#device", Static).update(DEVICE)
            app.action_show_tab(tab)
            await pilot.pause()
            if setup is not None:
                setup(app)
            await settled_screenshot(app, pilot)
            found.extend(clipped(app))
            # what a tab says is still there, whole, after a switch away and back (a tab hidden and shown again
            # is laid out again; which tab it was hidden behind does not matter to it)
            app.action_show_tab(TABS[(TABS.index(tab) + 1) % len(TABS)])
            await pilot.pause()
            app.action_show_tab(tab)
            await settled_screenshot(app, pilot)
            found.extend(f"after a tab switch: {f}" for f in clipped(app) if f not in found)
            await pilot.press("q")

    asyncio.run(scenario())
    assert found == [], "\n".join(found)
