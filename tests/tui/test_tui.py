"""Each tab of the TUI driven with Textual's pilot against the simulated board (sim://, real or accelerated time)."""

from __future__ import annotations

import asyncio
import json
import os
import re
import threading
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from textual.widgets import Checkbox, DataTable, Input, ProgressBar, RichLog

from hilstation.bench.ports import PortChoice, port_choices, recent_ports, remember_port
from hilstation.calib.record_format import RECORD_FORMAT, RECORD_VERSION
from hilstation.log.reader import CaptureFormatError, load_capture
from hilstation.protocol import SCHEMA_HASH
from hilstation.protocol.messages import DeviceInfo
from hilstation.transport.usb import SerialPortInfo
from hilstation.tui.app import BenchApp
from hilstation.tui.panes.calibrate import CalibratePane
from hilstation.tui.panes.capture import CapturePane
from hilstation.tui.panes.connect import ConnectPane
from hilstation.tui.panes.params import ParamsPane
from hilstation.tui.panes.push import PushPane
from hilstation.tui.panes.tumble import TumblePane
from hilstation.tui.panes.tune import TunePane
from hilstation.tui.plot import Plot
from tests.capture.test_capture_e2e import samples_on_disk
from tests.conftest import SUMMARY
from tests.device.test_session import fake_board
from tests.tui.helpers import confirm, connected, idle, log_text, message, press, rows, text, until

ROOT = Path(__file__).resolve().parents[2]
RECORD = {"format": RECORD_FORMAT, "version": RECORD_VERSION, "parameter_schema_hash": f"0x{SCHEMA_HASH:08X}"}
TEN_MIN = ROOT / "sample_logs" / "paper-10min.mcap"


def sim(name: str, speed: str = "4", extra: str = "") -> str:
    return f"sim://{name}?profile=paper&seed=2&speed={speed}&flash=none{extra}"


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Records, snapshots and recent ports go into the test's folder."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))


def test_connect_lists_ports_presets_and_recent_ones_and_connects(tmp_path: Path) -> None:
    remember_port("/dev/ttyACM7")
    serial = PortChoice("/dev/ttyACM0", "serial", "mbed Serial Port", "0d28:0204", "0240000034", "mbed Serial Port")

    async def scenario() -> None:
        app = BenchApp(None, ports=lambda: [serial, *port_choices()])
        async with app.run_test(size=(120, 40)) as pilot:
            listed = rows(app, "#ports")
            assert listed[0] == ["/dev/ttyACM0\nmbed Serial Port", "0d28:0204", "0240000034"]
            assert any(r[0].startswith("sim://") for r in listed)
            assert ["/dev/ttyACM7\nused before", "-", "-"] in listed
            assert not app.link
            url = app.query_one("#url", Input)
            url.value = sim("tui-connect")
            url.focus()
            await press(pilot, "enter")
            # the line that says so comes as a message after the link is up: wait for both
            await until(lambda: connected(app) and "connecting" not in message(app), what="the handshake", app=app)
            assert "mbed-LPC1768-sim" in text(app, "#device") and "connected" in message(app)
            assert app.query_one("TabbedContent").active == "live"  # type: ignore[attr-defined]
            await press(pilot, "q")
        assert recent_ports()[0] == sim("tui-connect")

    asyncio.run(scenario())


def test_connect_keys_work_at_once_and_a_port_that_fails_keeps_the_board_connected() -> None:
    """The list takes the arrows and enter as soon as the tab is shown (no tab to focus it first); its cursor is on
    the board in use; a port that does not answer leaves that board connected, streaming."""
    missing = PortChoice("/dev/hilstation-no-such-tty", "serial", "a serial port that is gone", None, None, None)
    ideal = "sim://?profile=ideal"

    async def scenario() -> None:
        app = BenchApp(None, ports=lambda: [missing, *port_choices()])
        async with app.run_test(size=(80, 24)) as pilot:
            table = app.query_one("#ports", DataTable)
            await until(lambda: table.has_focus, what="the list's focus at start", app=app)
            await press(pilot, "down", "down")  # at start, on the port list
            await until(lambda: table.cursor_row == 2, 10, "the cursor two rows down", app=app)
            await press(pilot, "up", "up")
            await until(lambda: table.cursor_row == 0, 10, "the cursor back up", app=app)
            await press(pilot, "enter")
            await until(lambda: "cannot connect" in message(app), what="the refusal of the missing port", app=app)
            assert "/dev/hilstation-no-such-tty" in message(app) and app.link is None
            url = app.query_one("#url", Input)
            url.value = sim("tui-keys")
            url.focus()
            await press(pilot, "enter")
            await until(lambda: connected(app), what="the simulated board", app=app)
            device = text(app, "#device")
            await press(pilot, "1")
            connect = app.query_one(ConnectPane)
            await until(lambda: table.has_focus, what="the list's focus", app=app)
            # the board in use is highlighted (listed as a recent port once connected), not the first row
            current = sim("tui-keys")
            await until(lambda: getattr(connect.highlighted(), "url", None) == current, 10, "its row", app=app)
            rows_now = [c.url for c in connect.choices]
            await press(pilot, "c")
            await until(lambda: "already connected" in message(app), app=app)
            for row in range(table.cursor_row - 1, -1, -1):
                await press(pilot, "up")
                await until(lambda r=row: table.cursor_row == r, 10, f"the cursor on row {row}", app=app)  # type: ignore[misc]
            await press(pilot, "c")
            await until(lambda: "cannot connect" in message(app) and idle(app), app=app)
            assert f"still connected to {sim('tui-keys')}" in message(app).replace("\n", " ")
            await until(lambda: connected(app), what="the board still streaming", app=app)
            assert text(app, "#device") == device and app.port == sim("tui-keys")
            samples = app.live.samples if app.live is not None else 0
            await until(lambda: app.live is not None and app.live.samples > samples + 20, app=app)
            target = rows_now.index(ideal)
            for row in range(1, target + 1):
                await press(pilot, "down")
                await until(lambda r=row: table.cursor_row == r, 10, f"the cursor on row {row}", app=app)  # type: ignore[misc]
            await press(pilot, "enter")
            await until(lambda: connected(app) and app.port == ideal, what="the ideal board", app=app)
            await press(pilot, "q")

    asyncio.run(scenario())


def test_an_mbed_is_named_as_such_by_its_usb_vendor_or_its_description() -> None:
    assert SerialPortInfo("/dev/ttyACM0", "DAPLink CMSIS-DAP", 0x0D28, 0x0204, "0240", "ARM").is_mbed
    assert SerialPortInfo("/dev/ttyACM1", "mbed Serial Port", None, None, None, None).is_mbed
    assert not SerialPortInfo("/dev/ttyUSB0", "CP2102 USB to UART", 0x10C4, 0xEA60, "0001", "Silicon Labs").is_mbed
    assert SerialPortInfo("/dev/ttyUSB0", "", 0x10C4, 0xEA60, None, None).vid_pid == "10c4:ea60"


@pytest.mark.parametrize(
    ("change", "refusal"),
    [
        ({"proto_major": 2, "proto_minor": 3}, "speaks protocol 2.3, this hilstation speaks 1.2"),
        ({"schema_hash": 0x12345678}, "parameter schema 0x12345678, this hilstation has 0x"),
    ],
)
def test_a_board_of_another_protocol_or_schema_is_refused_on_screen(change: dict[str, int], refusal: str) -> None:
    info = DeviceInfo(proto_major=1, proto_minor=0, schema_hash=SCHEMA_HASH, sample_period_us=10000, board_name="fake")
    path, stop, fds = fake_board(replace(info, **change))

    async def scenario() -> None:
        app = BenchApp(path)
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: "cannot connect" in message(app), what="the refusal", app=app)
            assert refusal in message(app).replace("\n", " ")
            assert app.link is None and "not connected" in text(app, "#device")
            await press(pilot, "q")

    try:
        asyncio.run(scenario())
    finally:
        stop.set()
        for fd in fds:
            os.close(fd)


def test_a_port_that_does_not_exist_is_reported_on_screen() -> None:
    async def scenario() -> None:
        app = BenchApp("/dev/hilstation-no-such-port")
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: "cannot connect" in message(app), app=app)
            assert "/dev/hilstation-no-such-port" in message(app)
            await press(pilot, "q")

    asyncio.run(scenario())


def test_a_worker_that_finishes_after_q_does_not_fail_the_app() -> None:
    # a parameter read or a job can end while q tears the panes down: its result has nowhere to go
    shown: list[str] = []

    async def scenario() -> None:
        app = BenchApp(None)
        async with app.run_test(size=(120, 40)) as pilot:
            app.ui(shown.append, "while running")
            pane = app.query_one(ParamsPane)
            await press(pilot, "q")
        late = threading.Thread(target=app.ui, args=(pane.show, None), daemon=True)
        late.start()
        late.join(10)
        assert not late.is_alive(), "a worker's result after the app ended blocked its thread"

    asyncio.run(scenario())
    assert shown == ["while running"]


@pytest.mark.slow
def test_live_view_at_100_hz_loses_nothing_counts_a_stopped_stream_as_no_loss_and_keeps_redrawing() -> None:
    async def scenario() -> None:
        app = BenchApp(sim("tui-live", speed="1"))
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app) and app.live is not None and app.live.samples >= 200, app=app)
            live = app.live
            assert live is not None
            plot = app.query_one("#gyro-plot", Plot)
            loop = asyncio.get_running_loop()
            draws0, t0 = plot.draws, loop.time()
            # The view is brought up to date at least 10 times a second and the plot keeps redrawing; how
            # often the timer fires on a loaded machine (and how many updates the screen folds into one
            # frame) is the machine's, so the rate is a reported figure, not a pass mark.
            assert app.live_tick_s <= 0.1
            await until(lambda: plot.draws - draws0 >= 20, what="20 redraws of the live plot", app=app)
            rate = (plot.draws - draws0) / (loop.time() - t0)
            view = live.view()
            assert view.rate_hz == pytest.approx(100.0, abs=0.01)  # device time, not wall time
            assert view.lost == 0 and view.gaps == 0
            # every sample of the 10 s window is there: contiguous sequence numbers, 10 ms apart
            assert np.allclose(np.diff(view.t_s), 0.01)
            await press(pilot, "space")
            await until(lambda: app.link is not None and not app.link.streaming, what="the stream to stop", app=app)
            stopped_at = live.samples
            await until(lambda: "stream stopped" in message(app), app=app)
            t1 = loop.time()
            await until(lambda: loop.time() - t1 >= 1.5, what="a paused stream", app=app)
            assert live.samples - stopped_at < 5  # at most what was in flight
            await press(pilot, "space")
            await until(lambda: live.samples > stopped_at + 100, what="the stream to resume", app=app)
            await pilot.pause(0.3)
            again = live.view()
            assert again.lost == 0 and again.gaps == 0  # the pause was no loss
            assert rows(app, "#figures")[2][:2] == ["lost", "0"]
            units = {r[0]: r[2] for r in rows(app, "#figures")}
            assert units["lost"] == "samples" and units["link errors"] == "frames"  # nothing clipped
            SUMMARY.append(f"TUI live view at 100 Hz: {rate:.1f} redraws/s, 0 lost over a stop and restart")
            await press(pilot, "q")

    asyncio.run(scenario())


@pytest.mark.slow
def test_live_view_at_10x_real_time_keeps_every_sample_a_capture_keeps() -> None:
    """The "10x real time" preset (1,000 samples a second): the live view keeps up as a capture does on this
    machine, the plots redrawing meanwhile: nothing lost by the host, nothing dropped by the board over a minute
    of device time (the garbage collector's full passes over the screen's objects used to stop the reader for
    100-150 ms, and the board dropped what it could not send)."""
    device_s = 60

    async def scenario() -> None:
        app = BenchApp(sim("tui-live10", speed="10"))
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app) and app.live is not None and app.live.samples > 0, app=app)
            live = app.live
            assert live is not None
            plot = app.query_one("#gyro-plot", Plot)
            start, draws = live.samples, plot.draws
            await until(lambda: live.samples >= start + device_s * 100, 60, f"{device_s} s of device time", app=app)
            view = live.view()
            assert plot.draws - draws >= 10  # the view was drawn all along, not starved to keep up
            assert (view.lost, view.gaps) == (0, 0)
            await until(lambda: live.view().status is not None, what="a STATUS", app=app)
            status = live.view().status
            assert status is not None and status.samples_dropped == 0
            SUMMARY.append(
                f"TUI live view at 10x: {view.samples:,} samples, 0 lost, 0 dropped, {plot.draws - draws} redraws"
            )
            await press(pilot, "q")

    asyncio.run(scenario())


@pytest.mark.slow
def test_capture_records_a_complete_file_while_the_live_view_keeps_running(tmp_path: Path) -> None:
    async def scenario() -> None:
        app = BenchApp(sim("tui-capture", speed="10"), captures=tmp_path / "captures")
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), app=app)
            await press(pilot, "3")
            pane = app.query_one(CapturePane)
            app.query_one("#cap-duration", Input).value = "20s"
            app.query_one("#cap-label", Input).value = "bench A"
            await press(pilot, "r")
            await until(lambda: app.job == "capture", what=f"the recording to start ({message(app)})", app=app)
            live = app.live
            assert live is not None
            await until(lambda: live.samples > 300, what="the live view during the recording", app=app)
            await until(lambda: pane.result is not None and app.job is None, 60, "the end of the recording", app=app)
            assert app.link is not None and app.link.streaming  # the port came back to the live view
            await press(pilot, "q")
        result = pane.result
        assert result is not None and result.reason == "complete"
        c = load_capture(result.path)
        assert c.samples.size == result.samples and c.lost_samples == result.lost and not c.truncated
        # every sample of the 20 s is in the file or was dropped by the board itself (its transmit buffer full on
        # a busy host at 10x real time), which its STATUS reports: the host lost none
        assert result.samples + result.lost == 2000 and result.lost <= (result.device_dropped or 0)
        assert c.meta("hilstation.capture")["label"] == "bench A"
        assert result.path.parent == tmp_path / "captures"

    asyncio.run(scenario())


def test_the_capture_tab_says_up_front_how_long_calibrate_and_tune_want_a_capture(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Said before recording, from the limits the workflows check (changed here: the tab follows, it holds no
    copy), and again when a recording shorter than them starts."""
    from hilstation.bench import tune as tune_workflow
    from hilstation.calib import calibrate as calibration

    monkeypatch.setattr(calibration, "MIN_STATIONARY_S", 31.0)
    monkeypatch.setattr(tune_workflow, "MIN_DEVICE_S", 61.0)

    async def scenario() -> None:
        app = BenchApp(sim("tui-needs", speed="10"))
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), app=app)
            await press(pilot, "3")
            shown = text(app, "#cap-figures").replace("\n", " ")
            assert "4 Calibrate wants at least 31 s of device time" in shown and "7 Tune at least 61 s" in shown
            app.query_one("#cap-duration", Input).value = "45s"
            await press(pilot, "r")
            await until(lambda: "recording into" in message(app), app=app)
            assert "too short for them" in message(app) and "7 Tune at least 61 s" in message(app).replace("\n", " ")
            await press(pilot, "q")

    asyncio.run(scenario())


def test_r_again_stops_a_recording_with_a_complete_file(tmp_path: Path) -> None:
    async def scenario() -> None:
        app = BenchApp(sim("tui-stop", speed="4"), captures=tmp_path / "captures")
        async with app.run_test(size=(80, 24)) as pilot:
            await until(lambda: connected(app), app=app)
            app.query_one("ContentTabs").focus()  # a tab's keys work whatever has the focus, at once
            await press(pilot, "3", "r")
            # the job starts before its worker takes the port over: until then the live view counts its own stream
            await until(lambda: app.live is not None and app.job == "capture" and not app.link.alive, app=app)
            assert app.live is not None
            started = app.live.samples  # from here the live view counts what the recording gets
            await until(lambda: app.live is not None and app.live.samples > started + 150, app=app)
            await press(pilot, "r")
            pane = app.query_one(CapturePane)
            await until(lambda: pane.result is not None and connected(app), what="the stop", app=app)
            await press(pilot, "q")
        result = pane.result
        assert result is not None and result.reason == "interrupted"
        assert list((tmp_path / "captures").iterdir()) == [result.path]  # one key, one recording
        c = load_capture(result.path)
        assert c.samples.size == result.samples > 100 and not c.truncated
        assert result.lost <= (result.device_dropped or 0)  # only what the board itself dropped

    asyncio.run(scenario())


@pytest.mark.slow
def test_calibrate_and_tune_follow_the_newest_capture_unless_the_user_typed_a_path_since(tmp_path: Path) -> None:
    """The message line says "4 Calibrate, 5 Thermal, 7 Tune use it": after every capture they do, whatever either
    held (the first capture, or a path typed before this capture); a path typed after it stays until the next one."""

    async def record(app: BenchApp, pilot: object) -> Path:
        pane = app.query_one(CapturePane)
        pane.result = None
        await press(pilot, "3", "r")  # type: ignore[arg-type]
        await until(lambda: pane.result is not None and connected(app), 60, "the recording", app=app)
        assert pane.result is not None
        # the tab's line comes to the app as a message, after the capture's path (which the fields follow); this
        # capture's line, not the one before it still on the bar
        saved = f"saved {pane.result.path} "
        used = "4 Calibrate, 5 Thermal, 7 Tune use it"
        await until(lambda: saved in message(app) and used in message(app), app=app)
        return pane.result.path

    def fields(app: BenchApp) -> tuple[str, str]:
        return app.query_one("#cal-file", Input).value, app.query_one("#tune-file", Input).value

    async def scenario() -> None:
        app = BenchApp(sim("tui-follow", speed="10"), captures=tmp_path / "captures")
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), app=app)
            await press(pilot, "3")
            app.query_one("#cap-duration", Input).value = "1s"
            first = await record(app, pilot)
            await press(pilot, "4")
            await until(lambda: fields(app) == (str(first), str(first)), 10, "the first capture in both", app=app)
            app.query_one("#tune-file", Input).value = "typed-before.mcap"  # typed before the next capture
            second = await record(app, pilot)
            assert second != first
            await press(pilot, "4")
            assert fields(app) == (str(second), str(second))
            app.query_one("#cal-file", Input).value = "typed-after.mcap"  # typed after it: the user's choice
            await press(pilot, "7", "4")
            assert fields(app) == ("typed-after.mcap", str(second))
            third = await record(app, pilot)
            assert fields(app) == (str(third), str(third))
            await press(pilot, "q")

    asyncio.run(scenario())


def recorded(folder: Path) -> int:
    """Samples a running capture in folder has flushed so far (0 before its file and its first chunk)."""
    try:
        return sum(samples_on_disk(path) for path in folder.glob("*.mcap"))
    except (CaptureFormatError, OSError):
        return 0  # not written far enough yet


def test_q_during_a_recording_ends_it_interrupted_as_ctrl_c_ends_the_cli_capture(tmp_path: Path) -> None:
    """q while recording: the recording is stopped and its end waited for before the app exits, and the file says
    "interrupted" (what `hilstation capture` says after Ctrl-C), complete up to then. It used to say "complete":
    the worker's progress reached a closing app, the error ended the recorder's loop, and an error-ended
    capture was labelled as if its duration had run out."""

    async def scenario() -> None:
        app = BenchApp(sim("tui-quit", speed="4"), captures=tmp_path / "captures")
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), app=app)
            await press(pilot, "3", "r")
            # the file's own samples, not the live view's (counted since the connect): a busy host starts the
            # recording late
            await until(lambda: app.job == "capture" and recorded(tmp_path / "captures") > 100, app=app)
            pane = app.query_one(CapturePane)
            await press(pilot, "q")
            # the quit waited for the recording's end: its result reached the screen before the app closed
            assert pane.result is not None and pane.result.reason == "interrupted"

    asyncio.run(scenario())
    (path,) = (tmp_path / "captures").iterdir()  # written and closed by the time the app has exited
    c = load_capture(path)
    assert c.meta("hilstation.summary")["reason"] == "interrupted" and not c.truncated
    assert c.samples.size > 100


def test_an_error_that_ends_a_capture_early_is_never_labelled_complete(tmp_path: Path) -> None:
    """The recorder's loop ended by an error (here the caller's progress callback raising, as a UI's does when its
    event loop is gone): the file is complete up to then and says "interrupted", whichever UI ran it."""
    from hilstation.bench.capture import CaptureRequest, capture

    out = tmp_path / "c.mcap"
    calls = []

    def progress(step: object) -> None:
        calls.append(step)
        if len(calls) >= 3:
            raise RuntimeError("the screen is gone")

    request = CaptureRequest(port=sim("tui-err", speed="4"), out=out, duration_s=3600)
    with pytest.raises(RuntimeError, match="the screen is gone"):
        capture(request, progress)  # type: ignore[arg-type]
    c = load_capture(out)
    assert c.meta("hilstation.summary")["reason"] == "interrupted" and c.samples.size > 0


def test_calibrate_shows_the_report_as_tables_with_units_and_the_allan_deviation(tmp_path: Path) -> None:
    async def scenario() -> None:
        app = BenchApp(None)
        async with app.run_test(size=(120, 40)) as pilot:
            await press(pilot, "4")
            app.query_one("#cal-file", Input).value = str(TEN_MIN)
            await press(pilot, "c")
            pane = app.query_one(CalibratePane)
            await until(lambda: pane.run_result is not None and idle(app), 60, "the calibration", app=app)
            gyro = rows(app, "#cal-gyro")
            assert [r[0] for r in gyro] == ["x", "y", "z"]
            assert all(abs(float(r[1])) < 2 for r in gyro)  # deg/s
            assert all(float(r[2]) > 0 for r in gyro)  # its 95 % interval
            accel = rows(app, "#cal-accel")
            assert [r[0] for r in accel] == ["x", "y", "z"]
            notes = text(app, "#cal-notes")
            assert "60,000 samples" in notes and "pitch sigma" in notes and "degC" in notes
            await press(pilot, "a")
            allan = app.query_one("#cal-allan", Plot)
            assert allan.log_x and allan.log_y and len(allan.series) == 3
            await press(pilot, "q")
        record = json.loads((tmp_path / "calibration" / f"{pane.run_result.meta.device_uid}.json").read_text())
        assert record["parameters"]["gyro_bias_x_dps"] == pytest.approx(float(gyro[0][1]), abs=1e-5)

    asyncio.run(scenario())


def test_calibrate_says_why_a_capture_cannot_be_calibrated() -> None:
    async def scenario() -> None:
        app = BenchApp(None)
        async with app.run_test(size=(80, 24)) as pilot:
            await press(pilot, "4")
            app.query_one("#cal-file", Input).value = "no-such.mcap"
            await press(pilot, "c")
            await until(lambda: "calibrate failed" in message(app) and idle(app), app=app)
            assert "no-such.mcap" in message(app)
            await press(pilot, "q")

    asyncio.run(scenario())


@pytest.mark.slow
def test_tune_with_the_bias_integrator_too_compares_both_fusion_stages(tmp_path: Path) -> None:
    """Ticking "bias integrator too" searches both fusion stages and shows each one's best beside the paper."""
    record = tmp_path / "both.json"

    async def scenario() -> None:
        app = BenchApp(None)
        app.last_record = record
        async with app.run_test(size=(120, 40)) as pilot:
            await press(pilot, "7")
            app.query_one("#tune-file", Input).value = str(TEN_MIN)
            app.query_one("#tune-fusion", Checkbox).value = True
            await press(pilot, "t")
            pane = app.query_one(TunePane)
            await until(lambda: pane.run_result is not None and idle(app), 180, "the search", app=app)
            summary = rows(app, "#tune-summary")
            assert [r[0] for r in summary] == ["paper", "in record", "best f0", "best f1"]
            assert pane.run_result.summary["combinations"] == 19_200  # calibration/tune-grid-fusion.toml
            assert {c.ki for c in pane.run_result.candidates} == {0.0, 0.01, 0.03, 0.1, 0.3}
            params = json.loads(record.read_text())["parameters"]
            assert params["fusion"] == pane.run_result.choice.winner.fusion
            await press(pilot, "q")

    asyncio.run(scenario())


@pytest.mark.slow
def test_tune_shows_paper_and_winner_draws_the_front_and_the_user_can_choose_another(tmp_path: Path) -> None:
    record = tmp_path / "paper.json"

    async def scenario() -> None:
        app = BenchApp(None)
        app.last_record = record
        async with app.run_test(size=(120, 40)) as pilot:
            await press(pilot, "7")
            app.query_one("#tune-file", Input).value = str(TEN_MIN)
            await press(pilot, "t")
            pane = app.query_one(TunePane)
            await until(lambda: pane.run_result is not None and idle(app), 120, "the search", app=app)
            summary = rows(app, "#tune-summary")
            assert [r[0] for r in summary] == ["paper", "in record"]
            assert summary[0][1:4] == ["0.985", "5/5", "5/5"]
            front = rows(app, "#tune-front")
            assert len(front) == len(pane.front) >= 3
            assert app.query_one("#tune-plot", Plot).series[1].x.size == len(front)
            table = app.query_one("#tune-front", DataTable)
            other = next(i for i, c in enumerate(pane.front) if c != pane.run_result.choice.winner)
            table.focus()
            table.move_cursor(row=other)
            await press(pilot, "u")
            chosen = pane.front[other]
            await until(lambda: "the record now holds" in message(app), app=app)
            params = json.loads(record.read_text())["parameters"]
            assert params["cf_b"] == pytest.approx(chosen.b)
            assert params["gyro_median_len"] == chosen.gyro_median_len
            tuning = json.loads(record.read_text())["tuning"]
            assert tuning["chosen_by"] == "the user, from the Pareto front"
            assert tuning["objective_winner"]["cf_b"] == pytest.approx(pane.run_result.choice.winner.b)
            await press(pilot, "q")

    asyncio.run(scenario())


def test_a_tune_failure_keeps_its_whole_reason_on_the_tab_across_tab_switches() -> None:
    async def scenario() -> None:
        app = BenchApp(None)
        async with app.run_test(size=(80, 24)) as pilot:
            await press(pilot, "7")
            app.query_one("#tune-file", Input).value = "no-such-capture-with-a-long-name-to-see-it-whole.mcap"
            await press(pilot, "t")
            await until(lambda: "tune failed" in message(app) and idle(app), app=app)
            await press(pilot, "1", "4", "8", "7")
            why = text(app, "#tune-why")
            assert why.startswith("tune failed: ") and "no-such-capture-with-a-long-name-to-see-it-whole.mcap" in why
            await press(pilot, "q")

    asyncio.run(scenario())


@pytest.mark.slow
def test_parameters_edits_are_checked_staged_and_committed_as_one_transaction() -> None:
    async def scenario() -> None:
        app = BenchApp(sim("tui-params"))
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), app=app)
            await press(pilot, "9")
            pane = app.query_one(ParamsPane)
            await until(lambda: pane.params is not None, app=app)
            table = app.query_one("#params-table", DataTable)
            head = rows(app, "#params-table")[0]
            assert len(head) == 6
            names = [r[0] for r in rows(app, "#params-table")]
            cf_b = rows(app, "#params-table")[names.index("cf_b")]
            assert cf_b[1:6] == ["0.985", "1", "0 .. 0.9999", "0.985", "same"]  # value unit range default flash
            generation = pane.params.generation
            table.focus()
            table.move_cursor(row=names.index("cf_b"))
            await press(pilot, "e")
            edit = app.query_one("#edit-value", Input)
            await until(lambda: edit.has_focus, what="the value editor", app=app)
            edit.value = "1.5"
            await press(pilot, "enter")
            await until(lambda: "cf_b = 1.5 is outside [0, 0.9999]" in message(app), what="the refusal", app=app)
            assert not pane.staged  # refused before anything is sent
            edit.value = "0.99"
            await press(pilot, "enter")
            await until(lambda: pane.staged == {"cf_b": "0.99"}, what="cf_b staged", app=app)
            table.focus()
            table.move_cursor(row=names.index("gyro_median_len"))
            await press(pilot, "e")
            await until(lambda: edit.has_focus, what="the value editor", app=app)
            edit.value = "7"
            await press(pilot, "enter")
            await until(lambda: pane.staged == {"cf_b": "0.99", "gyro_median_len": "7"}, what="both staged", app=app)
            await press(pilot, "c")
            await confirm(app, pilot)
            await until(lambda: pane.params is not None and pane.params.generation == generation + 1, app=app)
            # the table read again after the commit leaves the commit's line on the message bar (it said "16
            # parameters read" over it once the read was in, and a test on a busy machine could miss the line)
            assert "committed 2 change(s)" in message(app) and "saved" in message(app)
            values = {r.name: r for r in pane.params.rows}
            assert values["cf_b"].value == "0.99" and values["gyro_median_len"].value == "7"
            assert not values["cf_b"].unsaved  # saved on commit
            await press(pilot, "q")

    asyncio.run(scenario())


@pytest.mark.slow
def test_push_shows_the_diff_confirms_pushes_saves_reboots_verifies_and_rolls_back(tmp_path: Path) -> None:
    record = tmp_path / "record.json"
    record.write_text(json.dumps({**RECORD, "parameters": {"cf_b": 0.99, "accel_avg_len": 9}}))

    async def scenario() -> None:
        app = BenchApp(sim("tui-push"), root=tmp_path / "calibration")
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), app=app)
            await press(pilot, "8")
            app.query_one("#push-record", Input).value = str(record)
            app.query_one("#push-reboot").value = True  # type: ignore[attr-defined]
            await press(pilot, "a")
            await until(lambda: "d shows the diff first" in message(app), 10, "the refusal without a diff", app=app)
            await press(pilot, "d")
            pane = app.query_one(PushPane)
            await until(lambda: pane.plan is not None and idle(app), what="the diff", app=app)
            assert rows(app, "#push-diff") == [
                ["cf_b", "1", "0.985", "->", "0.99"],
                ["accel_avg_len", "samples", "5", "->", "9"],
            ]
            await press(pilot, "a")
            await confirm(app, pilot)
            await until(lambda: pane.outcome is not None and connected(app), 60, "the push", app=app)
            outcome = pane.outcome
            assert outcome.saved is not None and outcome.reboot_s is not None and outcome.snapshot is not None
            # the tab is not left showing the diff it pushed, nor a bar short of its end
            assert rows(app, "#push-diff") == [["(nothing differs: pushed, generation 1; d diffs again)", *[""] * 4]]
            assert app.query_one("#push-bar", ProgressBar).progress == 1.0
            pushed = "pushed 2 parameters: generation 1, saved to flash slot"
            await until(lambda: pushed in message(app), 10, "the pushed line", app=app)
            expected = ("2 of 2 differ", "read back bit for bit", "saved to flash slot", "rebooted: the board")

            def push_log() -> str:
                return log_text(app, "#push-log")

            # the steps reach the log through the UI's queue, which may still hold some when the outcome is in
            try:
                await until(lambda: all(re.sub(r"\s+", "", line) in push_log() for line in expected), app=app)
            except AssertionError as exc:
                raise AssertionError(f"{exc}; the push log holds {push_log()!r}") from None
            await press(pilot, "v")
            await until(lambda: pane.verification is not None and connected(app), 60, "verify", app=app)
            assert pane.verification.passed
            await until(lambda: "PASS" in message(app), 10, "the verdict's line", app=app)
            await press(pilot, "b")
            await confirm(app, pilot)
            await until(lambda: connected(app) and pane.outcome is not outcome, 60, "the rollback", app=app)
            rolled_back = r"rolled back 2 parameters: generation \d+, saved to flash slot"
            await until(lambda: re.match(rolled_back, message(app)), 10, "the rollback's line", app=app)
            assert rows(app, "#push-diff")[0][0].startswith("(nothing differs: rolled back, generation")
            assert pane.outcome is not None and pane.outcome.plan.rollback
            values = {c.spec.name: c.new for c in pane.outcome.plan.changes}
            assert values == {"cf_b": pytest.approx(0.985), "accel_avg_len": 5}
            await press(pilot, "q")

    asyncio.run(scenario())


def test_the_log_text_is_the_same_wherever_a_wrap_falls() -> None:
    """A line the log wraps (where depends on the line's length: a temporary folder's path, the log's width) reads
    back whole: log_text undoes the wrap, whatever the length of the text before the words that must be found."""

    async def scenario() -> None:
        app = BenchApp(None)
        async with app.run_test(size=(80, 24)) as pilot:
            await press(pilot, "8")
            log = app.query_one("#push-log", RichLog)
            await until(lambda: log.size.width > 0, what="the log's size", app=app)
            width = log.scrollable_content_region.width
            lines = [f"push /{'p' * n}/record.json: 2 of 2 differ" for n in range(width - 30, width + 5)]
            for line in lines:
                log.write(line)
            await until(lambda: len(log.lines) > len(lines), what="the lines, wrapped", app=app)
            shown = log_text(app, "#push-log")
            for line in lines:
                assert re.sub(r"\s+", "", line) in shown
            await press(pilot, "q")

    asyncio.run(scenario())


def test_a_push_the_board_refuses_shows_the_cli_message(tmp_path: Path) -> None:
    record = tmp_path / "bad.json"
    record.write_text(json.dumps({**RECORD, "parameters": {"cf_b": 2.0}}))  # beyond the schema

    async def scenario() -> None:
        app = BenchApp(sim("tui-refuse"), root=tmp_path / "calibration")
        async with app.run_test(size=(80, 24)) as pilot:
            await until(lambda: connected(app), app=app)
            await press(pilot, "8")
            app.query_one("#push-record", Input).value = str(record)
            await press(pilot, "d")
            await until(lambda: "diff failed" in message(app) and connected(app), app=app)
            assert f"{record}: cf_b = 2.0 is outside [0, 0.9999] 1; nothing was sent" in message(app).replace("\n", " ")
            await press(pilot, "q")

    asyncio.run(scenario())


@pytest.mark.slow
def test_guided_tumble_names_each_face_detects_it_records_one_capture_and_fits(tmp_path: Path) -> None:
    async def scenario() -> None:
        port = sim("tui-tumble", speed="8", extra="&motion=tumble:dwell=12,move=4")
        app = BenchApp(port, captures=tmp_path / "captures")
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), app=app)
            await press(pilot, "6")
            pane = app.query_one(TumblePane)
            await press(pilot, "g")
            await until(lambda: pane.state is not None, what="the guide", app=app)
            assert "next: turn the board" in text(app, "#pose")
            await until(
                lambda: pane.fit is not None or "refused" in text(app, "#tumble-result"), 120, "six faces", app=app
            )
            assert pane.state is not None and sorted(pane.state.done) == sorted(("+x", "-x", "+y", "-y", "+z", "-z"))
            assert pane.fit is not None, text(app, "#tumble-result")
            mp = pane.fit.multi_position
            assert mp is not None and mp.poses >= 6 and mp.residual_rms_mg < 5
            assert "residual |a| - 1 g" in text(app, "#tumble-result")
            await press(pilot, "q")

    asyncio.run(scenario())


def test_every_action_is_in_the_command_palette() -> None:
    async def scenario() -> None:
        app = BenchApp(None)
        async with app.run_test(size=(120, 40)) as pilot:
            titles = [c.title for c in app.get_system_commands(app.screen)]
            for pane in app.query("Pane"):
                for binding in pane.pane_bindings():  # type: ignore[attr-defined]
                    assert f"{pane.TITLE}: {binding.description} ({binding.key})" in titles  # type: ignore[attr-defined]
            assert "Show Calibrate (4)" in titles and "Stream on/off (space)" in titles
            # each action its own help, not its tab's description repeated
            helps = {c.title: c.help for c in app.get_system_commands(app.screen)}
            actions = {t: h for t, h in helps.items() if ": " in t and t.endswith(")")}
            assert len(actions) >= 20 and all(actions.values())
            assert len(set(actions.values())) == len(actions)
            tab_helps = {p.HELP for p in app.query("Pane")}  # type: ignore[attr-defined]
            assert not tab_helps & set(actions.values())
            await press(pilot, "q")

    asyncio.run(scenario())
