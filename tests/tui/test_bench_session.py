"""A whole bench session in the TUI, keys only, against the simulated board and the C firmware's host build:
connect, live, capture of one accelerated minute, calibrate, tune, push with save and reboot, verify."""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from textual.widgets import Input

from hilstation.log.reader import load_capture
from hilstation.tui.app import BenchApp
from hilstation.tui.panes.calibrate import CalibratePane
from hilstation.tui.panes.capture import CapturePane
from hilstation.tui.panes.push import PushPane
from hilstation.tui.panes.tune import TunePane
from tests.conftest import SUMMARY
from tests.fw.device import start_fw_host, stop_fw_host
from tests.loop.boards import sensor_file
from tests.tui.helpers import confirm, connected, idle, message, press, rows, until

pytestmark = [pytest.mark.slow, pytest.mark.waits]  # a whole bench session against both boards at 5x real time


@pytest.fixture(params=["sim", "fw-host"])
def board(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[tuple[str, str]]:
    """(kind, port) of a board running five times faster than real time, its flash in tmp_path."""
    if request.param == "sim":
        yield "sim", f"sim://session?profile=paper&seed=3&speed=5&flash={tmp_path / 'sim.flash'}"
        return
    build_dir = request.getfixturevalue("fw_host_binary")
    sensors = sensor_file(tmp_path / "sensors.bin")
    path, proc = start_fw_host(build_dir, sensors=sensors, flash=tmp_path / "fw.flash", speed=5.0)
    try:
        yield "fw-host", path
    finally:
        assert stop_fw_host(proc) == 0


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))


def failed(app: BenchApp) -> bool:
    """A workflow ended with an error (the message line says which)."""
    return app.job is None and "failed" in message(app)


def live_loss_accounted(app: BenchApp) -> bool:
    """What the live view lost, the board's STATUS counts as dropped (nothing vanished between them)."""
    view = app.live.view() if app.live is not None else None
    return view is not None and (
        view.lost == 0 or (view.status is not None and view.lost <= view.status.samples_dropped)
    )


async def _key(pilot: object, *keys: str) -> None:
    await press(pilot, *keys)  # type: ignore[arg-type]


def test_a_whole_bench_session_in_the_tui(board: tuple[str, str], tmp_path: Path) -> None:
    kind, port = board
    stages: dict[str, float] = {}

    async def scenario() -> None:
        app = BenchApp(None, captures=tmp_path / "captures", root=tmp_path / "calibration")
        started = time.monotonic()
        async with app.run_test(size=(120, 40)) as pilot:
            # connect: type the port, enter
            url = app.query_one("#url", Input)
            url.value = port
            url.focus()
            await _key(pilot, "enter")
            await until(lambda: connected(app), what="the handshake", app=app)
            # live
            await until(lambda: app.live is not None and app.live.samples > 200, what="the live view", app=app)
            # a busy host can make the board drop samples (its transmit buffer full): the live view counts them
            # from sample_seq, and the board's next STATUS accounts for every one
            await until(lambda: live_loss_accounted(app), what="the board's count of the live view's loss", app=app)
            view = app.live.view()
            assert view.samples > 200 and view.rate_hz <= 100.01
            assert view.lost > 0 or view.rate_hz > 50
            assert np.allclose(np.round(np.diff(view.t_s) / 0.01), np.diff(view.t_s) / 0.01)  # 10 ms steps
            stages["connect + live"] = time.monotonic() - started
            # capture one minute of device time
            await _key(pilot, "3")
            app.query_one("#cap-duration", Input).value = "1m"
            await _key(pilot, "r")
            capture = app.query_one(CapturePane)
            await until(lambda: capture.result is not None and connected(app), 120, "the one-minute capture", app=app)
            assert capture.result is not None and capture.result.reason == "complete"
            # a busy host can make the board drop samples (its transmit buffer full): counted exactly, never hidden
            result = capture.result
            assert result.samples + result.lost == 6000 and result.lost <= (result.device_dropped or 0)
            stages["capture"] = time.monotonic() - started
            # calibrate the capture just recorded
            await _key(pilot, "4", "c")
            calibrate = app.query_one(CalibratePane)
            await until(
                lambda: (calibrate.run_result is not None and idle(app)) or failed(app), 120, "the calibration", app=app
            )
            assert not failed(app), message(app)
            assert calibrate.run_result is not None and calibrate.run_result.meta.samples == result.samples
            record = calibrate.run_result.record_path
            assert record is not None and record.exists()
            stages["calibrate"] = time.monotonic() - started
            # tune on it
            await _key(pilot, "7", "t")
            tune = app.query_one(TunePane)
            await until(lambda: (tune.run_result is not None and idle(app)) or failed(app), 180, "the search", app=app)
            assert not failed(app), message(app)
            assert tune.run_result is not None and tune.run_result.record_path == record
            stages["tune"] = time.monotonic() - started
            # push with save and reboot, then verify
            await _key(pilot, "8")
            await until(lambda: app.query_one("#push-record", Input).value == str(record), 10, "the push tab", app=app)
            app.query_one("#push-reboot").value = True  # type: ignore[attr-defined]
            await _key(pilot, "d")
            push = app.query_one(PushPane)
            await until(lambda: push.plan is not None and idle(app), 60, "the diff", app=app)
            assert rows(app, "#push-diff")  # the calibration changed the biases at least
            await _key(pilot, "a")
            await confirm(app, pilot)
            await until(lambda: push.outcome is not None and connected(app), 120, "the push", app=app)
            outcome = push.outcome
            assert outcome is not None and outcome.saved is not None and outcome.reboot_s is not None
            stages["push + save + reboot"] = time.monotonic() - started
            await _key(pilot, "v")
            await until(lambda: push.verification is not None and connected(app), 120, "verify", app=app)
            assert push.verification is not None and push.verification.passed, message(app)
            stages["verify"] = time.monotonic() - started
            params = json.loads(record.read_text())["parameters"]
            assert push.verification.summary["parameters"]["cf_b"] == pytest.approx(params["cf_b"], rel=1e-6)
            await _key(pilot, "q")
        assert capture.result is not None
        assert load_capture(capture.result.path).samples.size == capture.result.samples

    asyncio.run(scenario())
    steps = ", ".join(f"{name} {t:.1f} s" for name, t in stages.items())
    SUMMARY.append(f"TUI bench session on the {kind} board (5x real time): {steps}")
