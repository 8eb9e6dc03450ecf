"""SVG snapshots of every tab at 120x40 and 80x24, in a fixed state built from the repository's own data.

The snapshots are the screenshots of docs/tui.md (docs/tui/*.svg): a change to a screen shows up as a
failing test and, once looked at, is taken with HILSTATION_UPDATE_SNAPSHOTS=1. Each is also checked for
what must never happen at either size: a clipped unit or a horizontal scrollbar in a table.
"""

from __future__ import annotations

import asyncio
import os
import time
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from textual.widgets import DataTable, Static

from hilstation.bench.board import BoardLink
from hilstation.bench.calibrate import CalibrateRequest, calibrate
from hilstation.bench.live import LiveStream
from hilstation.bench.ports import SIM_PRESETS, PortChoice
from hilstation.bench.poses import PoseState
from hilstation.bench.progress import Step
from hilstation.bench.push import PushRequest, push
from hilstation.bench.tune import TuneRequest, tune
from hilstation.calib.thermal import fit_thermal
from hilstation.log.reader import load_capture
from hilstation.protocol import Received
from hilstation.protocol.frame import Header
from hilstation.protocol.messages import Log, MsgType, Sample, Status
from hilstation.tui.app import BenchApp
from hilstation.tui.panes.calibrate import CalibratePane
from hilstation.tui.panes.capture import CapturePane
from hilstation.tui.panes.live import LivePane
from hilstation.tui.panes.params import ParamsPane
from hilstation.tui.panes.push import PushPane
from hilstation.tui.panes.thermal import ThermalPane
from hilstation.tui.panes.tumble import TumblePane
from hilstation.tui.panes.tune import TunePane
from tests.bench.thermal_run import chamber
from tests.tui.settle import settled_screenshot

ROOT = Path(__file__).resolve().parents[2]
SNAPSHOTS = ROOT / "docs" / "tui"
SIZES = ((120, 40), (80, 24))
UPDATE = os.environ.get("HILSTATION_UPDATE_SNAPSHOTS") == "1"
DEVICE = "mbed-LPC1768-sim  uid 0123456789abcdef0123456789abcdef  fw 0.1.0  protocol 1.0  ITG3200 + ADXL345  100 Hz"
PORTS = [
    PortChoice("/dev/ttyACM0", "serial", "mbed Serial Port", "0d28:0204", "0240000034", "mbed Serial Port"),
    *SIM_PRESETS,
]


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Relative paths on screen (sample_logs/..., calibration/...), whatever the test's folder."""
    (tmp_path / "sample_logs").mkdir()
    (tmp_path / "sample_logs" / "paper-10min.mcap").symlink_to(ROOT / "sample_logs" / "paper-10min.mcap")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))


def _live_stream() -> LiveStream:
    """The last ten seconds of sample_logs/paper-10min.mcap as the board streamed them, a STATUS and a LOG."""
    c = load_capture(Path("sample_logs/paper-10min.mcap"))
    live = LiveStream(float(c.device["gyro_lsb_per_dps"]), float(c.device["accel_lsb_per_g"]))
    s = c.samples[-1000:]
    header = Header(int(MsgType.SAMPLE), 1)
    for row in s:
        live(
            Received(
                header,
                Sample(
                    device_time_us=int(row["device_time_us"]),
                    sample_seq=int(row["sample_seq"]),
                    param_generation=int(row["param_generation"]),
                    sample_flags=int(row["sample_flags"]),
                    gyro_raw_lsb=tuple(int(v) for v in row["gyro_raw_lsb"]),
                    accel_raw_lsb=tuple(int(v) for v in row["accel_raw_lsb"]),
                    temp_raw_lsb=int(row["temp_raw_lsb"]),
                    pitch_deg=float(row["pitch_deg"]),
                    roll_deg=float(row["roll_deg"]),
                ),
            )
        )
    live(Received(header, Status(uptime_ms=600_000, samples_produced=60_000, rx_frames_ok=42, tx_highwater_bytes=306)))
    live(Received(header, Log(level=1, device_time_ms=12, text="hs_fw 0.1.0 ready: ITG-3200 + ADXL345 at 100 Hz")))
    return live


def _live(app: BenchApp) -> None:
    app.query_one(LivePane).show(_live_stream().view(), 0)


def _capture(app: BenchApp) -> None:
    pane = app.query_one(CapturePane)
    pane.recording = Path("captures/01234567-20261215T120000Z.mcap")
    pane._started = time.monotonic() - 12.2
    figures = {
        "device_s": 1234.5,
        "duration_s": 3600.0,
        "remaining_s": 2365.5,
        "samples": 123_448,
        "lost": 2,
        "link_errors": 1,
        "outages": 0,
        "rate_hz": 100.0,
        "wall_s": 12.2,
        "connected": True,
    }
    pane._show_progress(Step("record", "", 1234.5 / 3600, figures))


def _calibrate(app: BenchApp) -> None:
    run = calibrate(CalibrateRequest(Path("sample_logs/paper-10min.mcap"), out=Path("calibration/paper.json")))
    pane = app.query_one(CalibratePane)
    pane.query_one("#cal-file").value = "sample_logs/paper-10min.mcap"  # type: ignore[attr-defined]
    pane.show_run(run)


def _allan(app: BenchApp) -> None:
    _calibrate(app)
    app.query_one(CalibratePane).action_toggle_allan()


def _thermal(app: BenchApp) -> None:
    """The watch 18 minutes into a ramp at 1.33 degC/min, the board moved for 2 of them (a hole it says); the fit of a
    synthetic chamber run (tests/bench/thermal_run.py: heat-cool, the bias lagging 30 s behind the die sensor)."""
    pane = app.query_one(ThermalPane)
    ramp = chamber([(0.0, 5.0), (1080.0, 29.0)], moved=[(480.0, 600.0)])
    pane.watcher.add(ramp.time_s, ramp.temp_degc, ramp.gyro_dps, ramp.accel_g)
    pane.show_watch(pane.watcher.state())
    run = chamber([(0.0, 5.0), (1500.0, 45.0), (1800.0, 45.0), (3300.0, 5.0)], lag_s=30.0)
    pane.query_one("#th-file").value = "captures/01234567-thermal-20261215T120000Z.mcap"  # type: ignore[attr-defined]
    pane.show_fit(
        fit_thermal(run.temp_degc, run.time_s, run.gyro_dps, run.accel_g),
        Path("calibration/0123456789abcdef0123456789abcdef.json"),
    )


def _thermal_residuals(app: BenchApp) -> None:
    _thermal(app)
    app.query_one(ThermalPane).action_view()


def _tumble(app: BenchApp) -> None:
    app.query_one(TumblePane).show_state(PoseState(("+z", "-z", "+x"), "-x", 2.4, "-x", False))


def _tune(app: BenchApp) -> None:
    run = tune(TuneRequest(Path("sample_logs/paper-10min.mcap"), record=Path("calibration/paper.json"), jobs=1))
    run.summary["seconds"] = 1.0  # the one figure that depends on the machine
    app.query_one(TunePane).show_run(run)


def _push(app: BenchApp) -> None:
    record = Path("calibration/paper.json")
    calibrate(CalibrateRequest(Path("sample_logs/paper-10min.mcap"), out=record))
    pane = app.query_one(PushPane)
    pane.query_one("#push-record").value = str(record)  # type: ignore[attr-defined]
    outcome = push(
        PushRequest("sim://snap?profile=paper&speed=max&flash=none", record=record, dry_run=True, any_board=True),
        pane._show_step,
    )
    pane._diffed(outcome)


def _params(app: BenchApp) -> None:
    link = BoardLink("sim://snap-params?profile=paper&speed=max&flash=none")
    try:
        link.open()
        params = link.parameters()
    finally:
        link.close()
    pane = app.query_one(ParamsPane)
    pane.staged = {"cf_b": "0.99"}
    pane.show(params, quiet=True)


SCREENS: dict[str, tuple[str, Callable[[BenchApp], None] | None]] = {
    "connect": ("connect", None),
    "live": ("live", _live),
    "capture": ("capture", _capture),
    "calibrate": ("calibrate", _calibrate),
    "allan": ("calibrate", _allan),
    "thermal": ("thermal", _thermal),
    "thermal-residuals": ("thermal", _thermal_residuals),
    "tumble": ("tumble", _tumble),
    "tune": ("tune", _tune),
    "push": ("push", _push),
    "params": ("params", _params),
}


def _run(coro: Callable[[], Coroutine[Any, Any, None]]) -> None:
    asyncio.run(coro())


@pytest.mark.parametrize("size", SIZES, ids=lambda s: f"{s[0]}x{s[1]}")
@pytest.mark.parametrize("screen", list(SCREENS))
def test_screen_snapshot(screen: str, size: tuple[int, int]) -> None:
    tab, setup = SCREENS[screen]
    svg: dict[str, str] = {}
    clipped: list[str] = []

    async def scenario() -> None:
        app = BenchApp(None, ports=lambda: PORTS, live_tick_s=3600.0)
        async with app.run_test(size=size) as pilot:
            app.query_one("#device", Static).update(DEVICE)
            app.action_show_tab(tab)
            await pilot.pause()
            if setup is not None:
                setup(app)
            await pilot.pause()  # what the tab said of it (a message to the app) is in: the line is cleared after
            app.say("")
            svg["text"] = await settled_screenshot(app, pilot, f"hilstation {screen} {size[0]}x{size[1]}")
            clipped.extend(
                f"#{t.id} scrolls sideways" for t in app.active_pane.query(DataTable) if t.show_horizontal_scrollbar
            )
            await pilot.press("q")

    _run(scenario)
    assert clipped == []
    path = SNAPSHOTS / f"{screen}-{size[0]}x{size[1]}.svg"
    if UPDATE or not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(svg["text"])
        if not UPDATE:
            pytest.fail(f"{path.relative_to(ROOT)} did not exist; it was written: look at it and commit it")
    assert svg["text"] == path.read_text(), (
        f"{path.relative_to(ROOT)} differs from the screen: look at the new one "
        "(HILSTATION_UPDATE_SNAPSHOTS=1 writes it) and commit it if it is right"
    )


def test_snapshots_are_deterministic() -> None:
    """The same state twice gives the same SVG (no clock, no random id in it)."""
    out = []

    async def scenario() -> None:
        app = BenchApp(None, ports=lambda: PORTS, live_tick_s=3600.0)
        async with app.run_test(size=(80, 24)) as pilot:
            app.action_show_tab("live")
            await pilot.pause()
            _live(app)
            out.append(await settled_screenshot(app, pilot))
            await pilot.press("q")

    _run(scenario)
    _run(scenario)
    assert out[0] == out[1]
    assert np.char.count(out[0], "terminal").item() > 0


@pytest.mark.parametrize("columns", ["40", "300"])
def test_a_screen_does_not_depend_on_the_terminal_the_tests_run_in(
    columns: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same state gives the same screen whatever COLUMNS says (a log wrapped at the console's width, 80 or the
    terminal's, instead of its own): a snapshot must not pass in one shell and fail in another."""
    monkeypatch.setenv("COLUMNS", columns)
    for size in SIZES:
        test_screen_snapshot("push", size)
        test_screen_snapshot("live", size)
