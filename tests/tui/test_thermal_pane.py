"""5 Thermal driven with Textual's pilot against the simulated board: the watch's figures on a board in a chamber
ramp, the warm-up recorded, a chamber run's capture fitted (the tables, the notes, the plots, the record Push
takes), and what the tab says of a capture it cannot fit."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path

import pytest
from textual.widgets import ContentSwitcher, Input

from hilstation.tui.app import BenchApp
from hilstation.tui.panes.thermal import ThermalPane
from hilstation.tui.plot import Plot
from tests.conftest import hilstation, made_once
from tests.tui.helpers import connected, idle, message, press, rows, text, until

ROOT = Path(__file__).resolve().parents[2]
TEN_MIN = ROOT / "sample_logs" / "paper-10min.mcap"
PROFILE = "itg3200-adxl345"


def chamber_board(name: str, program: str = "ramp", speed: str = "40") -> str:
    return f"sim://{name}?profile={PROFILE}&thermal={program}&seed=3&speed={speed}&flash=none"


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Records and captures go into the test's folder."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))


@pytest.fixture(scope="session")
def heat_cool(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The simulator's heat-cool chamber run (55 min, 5 -> 45 -> 5 degC) captured once for the whole run."""

    def make(folder: Path) -> None:
        port = f"sim://?profile={PROFILE}&thermal=heat-cool&seed=1&speed=max&flash=none"
        out = folder / "heat-cool.mcap"
        proc = hilstation("capture", "--port", port, "--duration", "55m", "--out", str(out), "--quiet")
        assert proc.returncode == 0, proc.stderr

    return made_once(tmp_path_factory, "tui-heat-cool", make) / "heat-cool.mcap"


@pytest.mark.slow
def test_the_watch_shows_t_and_its_ramp_moving_on_a_board_in_a_chamber_ramp() -> None:
    async def scenario() -> None:
        app = BenchApp(chamber_board("tui-thermal-watch"))
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), what="the chamber board", app=app)
            pane = app.query_one(ThermalPane)
            # watched from the connect on, whichever tab is shown
            await until(lambda: pane.watcher.state().temp_degc is not None, 20, "a temperature", app=app)
            await press(pilot, "5")
            first = pane.watcher.state()
            assert first.temp_degc is not None
            await until(
                lambda: (pane.watcher.state().temp_degc or 0) > first.temp_degc + 1.0, 30, "1 degC of ramp", app=app
            )
            await until(lambda: pane.watcher.state().ramp_degc_per_min is not None, 30, "the ramp", app=app)
            s = pane.watcher.state()
            assert s.ramp_degc_per_min == pytest.approx(40 / 30, abs=0.3)  # ramp: 5 -> 45 degC in 30 min
            assert s.still is True and len(s.coverage.still_s) >= 2
            await until(lambda: f"T {pane.watcher.state().temp_degc:.2f} degC" in text(app, "#th-watch"), 10, app=app)
            shown = text(app, "#th-watch")
            assert "dT/dt +1." in shown and "degC/min" in shown and "still" in shown and "coverage" in shown
            assert "not yet: range" in shown  # a few degrees so far
            await press(pilot, "q")

    asyncio.run(scenario())


@pytest.mark.slow
def test_r_records_the_warm_up_the_watch_counts_from_it_and_the_fit_says_not_enough(tmp_path: Path) -> None:
    async def scenario() -> None:
        app = BenchApp(chamber_board("tui-thermal-record"), captures=tmp_path / "captures")
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), what="the chamber board", app=app)
            pane = app.query_one(ThermalPane)
            await until(lambda: pane.watcher.state().watched_s > 20, 30, "the watch to run a while", app=app)
            await press(pilot, "5")
            pane.query_one("#th-duration", Input).value = "2m"
            await press(pilot, "r")
            await until(lambda: pane.recording is not None, 10, "the recording", app=app)
            assert pane.watcher.state().watched_s < 20  # it started over with the recording
            await until(
                lambda: pane.recording is None and idle(app) and "saved" in message(app),
                60,
                "the recording's end and its message",
                app=app,
            )
            path = Path(pane.query_one("#th-file", Input).value)
            assert path.parent == tmp_path / "captures" and "thermal" in path.name and path.exists()
            assert "saved" in message(app) and "c fits it" in message(app)
            await press(pilot, "c")
            # the fit, and its message: the message bar takes it a moment after the fit is shown
            await until(
                lambda: pane.fit is not None and idle(app) and "fitting" not in message(app), 60, "the fit", app=app
            )
            assert pane.fit is not None and not pane.fit.enough  # 2 minutes: under 3 degC, 2 of 10 min still
            assert "NOT enough" in message(app) and "leaves it as it was" in message(app)
            notes = text(app, "#th-notes")
            assert "NOT enough" in notes and "less than 10 degC" in notes
            record = json.loads(Path(str(app.last_record)).read_text())
            assert "thermal" in record and record["parameters"].get("thermal_enable", 0) == 0
            await press(pilot, "q")

    asyncio.run(scenario())


@pytest.mark.slow
def test_fitting_a_chamber_run_shows_the_tables_writes_the_record_push_takes_and_draws_the_residuals(
    heat_cool: Path,
) -> None:
    async def scenario() -> None:
        app = BenchApp(None)
        async with app.run_test(size=(120, 40)) as pilot:
            await press(pilot, "5")
            pane = app.query_one(ThermalPane)
            pane.query_one("#th-file", Input).value = str(heat_cool)
            await press(pilot, "c")
            await until(
                lambda: pane.fit is not None and idle(app) and "fitting" not in message(app),
                120,
                "the thermal fit and its message",
                app=app,
            )
            gyro, accel = rows(app, "#th-gyro"), rows(app, "#th-accel")
            assert [r[0] for r in gyro] == ["x", "y", "z"] and [r[0] for r in accel] == ["x", "y", "z"]
            assert [r[1] for r in gyro] == ["3", "3", "3"]  # the simulator's cubic
            assert all("+-" in r[2] and "\n" in r[3] for r in gyro)  # value over its 95% half-width
            assert all(r[8] != "-" for r in gyro)  # heating and cooling: a gap
            notes = text(app, "#th-notes")
            assert "enough" in notes and "thermal_enable 1" in notes and "record written to" in notes
            assert "turns the compensation on" in message(app)
            record_path = Path(str(app.last_record))
            record = json.loads(record_path.read_text())
            assert record["parameters"]["thermal_enable"] == 1
            assert len(record["thermal"]["gyro"]["axes"]) == 3
            await press(pilot, "8")  # Push takes the record written here
            await until(lambda: app.query_one("#push-record", Input).value == str(record_path), 10, app=app)
            await press(pilot, "5", "v")
            view = pane.query_one("#th-view", ContentSwitcher)
            plot = pane.query_one("#th-gyro-plot", Plot)
            await until(lambda: pane.view_mode == "residuals", 10, "the residuals", app=app)
            assert view.current == "th-plots" and "residual" in str(plot.border_title)
            bins = len(pane.fit.bins.n) if pane.fit is not None else 0
            # the midline, then each axis's heating and cooling bins: every bin once an axis
            assert len(plot.series) == 7 and sum(s.x.size for s in plot.series[1:]) == 3 * bins
            assert {s.points for s in plot.series[1:]} == {True} and plot.y_range is not None
            await press(pilot, "v")
            await until(lambda: pane.view_mode == "curve", 10, "the bias curve", app=app)
            assert "less at T_ref" in str(plot.border_title) and len(plot.series) == 6
            await press(pilot, "v")
            await until(lambda: view.current == "th-tables", 10, "the tables again", app=app)
            await press(pilot, "q")

    asyncio.run(scenario())


def test_a_capture_the_fit_refuses_is_one_line_and_its_reason_stays_in_the_notes() -> None:
    async def scenario() -> None:
        app = BenchApp(None)
        async with app.run_test(size=(80, 24)) as pilot:
            await press(pilot, "5")
            await press(pilot, "c")
            await until(lambda: "no capture" in message(app), 10, app=app)
            assert app.query_one("#message").has_class("error")
            pane = app.query_one(ThermalPane)
            pane.query_one("#th-file", Input).value = str(TEN_MIN)  # ten still minutes at the paper board's warm-up
            await press(pilot, "c")
            await until(lambda: "thermal fit failed" in message(app) and idle(app), 60, "the refusal", app=app)
            line = message(app)
            assert app.query_one("#message").has_class("error") and "Traceback" not in line
            assert "thermal fit failed" in text(app, "#th-notes") and pane.fit is None
            await press(pilot, "r")  # no board: nothing to record from
            await until(lambda: "not connected" in message(app), 10, app=app)
            await press(pilot, "q")

    asyncio.run(scenario())
