"""The live scope driven by a simulated board under Qt's offscreen platform: every sample received is plotted,
the display's skips are counted when it stops taking, the host chain runs beside the board's, the CLI over a
real pty, its refusal without a display, and the TUI's key that opens it."""

from __future__ import annotations

import asyncio
import os
import re
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hilstation.bench.scope import ScopeFeed
from tests.conftest import SUMMARY, poll_until
from tests.sim_process import StartSim

BOARD = "sim://?profile=paper&seed=4&flash=none"  # real time: 100 samples a second


@pytest.mark.slow
def test_every_sample_received_is_plotted_and_the_host_chain_follows_the_board() -> None:
    import pyqtgraph as pg

    from hilstation.plots.scope import ScopeWindow

    app = pg.mkQApp("test")
    feed = ScopeFeed(BOARD)
    feed.open()
    try:
        window = ScopeWindow(feed, frame_ms=10)
        window.show()

        def enough() -> bool:
            app.processEvents()
            return feed.counts().received >= 400

        poll_until(enough, 60, "400 samples on the scope", interval_s=0.01)
        result = window.finish()
    finally:
        feed.close()
    c = result.counts
    assert c.received >= 400 and result.plotted == c.received == c.taken and c.skipped == 0
    assert result.frames > 10
    # the traces hold the last 10 s, every sample of it: 100 Hz, no decimation
    shown = window.ring.window(10.0)
    assert shown.shape[0] == min(c.received, 1001) or shown.shape[0] == min(c.received, 1000)
    assert np.all(np.diff(shown[:, 0]) > 0) and shown[-1, 0] == 0.0
    # the host chain with the board's parameters converges on the board's own angles (b = 0.985: a 0.66 s
    # time constant; 400 samples in, what is left of the start is below 0.01 deg)
    last = window.ring.rows[window.ring.size - 50 : window.ring.size]
    assert np.max(np.abs(last[:, 7] - last[:, 9])) < 0.02  # pitch: board against host
    assert np.max(np.abs(last[:, 8] - last[:, 10])) < 0.02  # roll
    status = window.status_line()
    assert f"received {c.received:,}" in status and f"plotted {result.plotted:,}" in status
    assert "display skipped 0" in status


def test_a_display_that_stops_taking_has_its_skips_counted() -> None:
    feed = ScopeFeed(BOARD, max_pending_s=0.5)  # 50 samples may wait
    feed.open()
    try:
        poll_until(lambda: feed.counts().received >= 150, 60, "150 samples")
        feed.stop_stream()
        batch = feed.take()
        c = feed.counts()
    finally:
        feed.close()
    assert c.skipped >= 100 and batch.size == c.taken <= 50
    assert c.received == c.taken + c.skipped


def _offscreen_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["QT_QPA_PLATFORM"] = "offscreen"
    return env


@pytest.mark.slow
def test_the_cli_scope_over_a_pty_plots_what_it_receives(tmp_path: Path, sims: StartSim) -> None:
    sim = sims()  # `hilstation sim` on a real pty, real time
    try:
        picture = tmp_path / "scope.png"
        proc = subprocess.run(
            [sys.executable, "-m", "hilstation", "scope", "--port", str(sim.link), "--duration", "4s",
             "--picture", str(picture)],
            capture_output=True, text=True, timeout=120, env=_offscreen_env(), check=False,
        )  # fmt: skip
    finally:
        sim.stop()
    assert proc.returncode == 0, proc.stderr
    m = re.search(
        r"scope: ([\d,]+) samples received, ([\d,]+) plotted, ([\d,]+) skipped by the display; (\d+) frames in "
        r"([\d.]+) s \(([\d.]+) frames/s\); lost (\d+)",
        proc.stderr,
    )
    assert m, proc.stderr
    received, plotted, skipped = (int(m.group(i).replace(",", "")) for i in (1, 2, 3))
    assert received >= 250 and plotted == received and skipped == 0 and int(m.group(7)) == 0
    png = picture.read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", png[16:24]) == (1200, 900)
    SUMMARY.append(
        f"scope over a pty at 100 Hz: {received} received, {plotted} plotted, {skipped} skipped, "
        f"{float(m.group(6)):.1f} frames/s"
    )


def test_without_a_display_the_scope_says_so_in_one_line() -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM")}
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", "scope", "--port", BOARD],
        capture_output=True, text=True, timeout=60, env=env, check=False,
    )  # fmt: skip
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "no graphical display" in proc.stderr


def test_the_tui_opens_the_scope_with_w_and_says_why_not_without_a_display(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from hilstation import plots
    from hilstation.tui.app import SCOPE_JOB, BenchApp
    from tests.tui.helpers import connected, message, press, until

    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))

    async def scenario() -> None:
        app = BenchApp(BOARD)
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: connected(app), 30, "the board", app)
            monkeypatch.delenv("DISPLAY", raising=False)
            monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
            monkeypatch.setattr(plots, "OFFSCREEN_BY_DEFAULT", True)
            await press(pilot, "w")
            await until(lambda: "no graphical display" in message(app), 10, "the reason", app)
            assert app.job is None
            # with a display (offscreen, as chosen by a user), w opens the window and w again closes it
            monkeypatch.setattr(plots, "OFFSCREEN_BY_DEFAULT", False)
            monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
            await press(pilot, "w")
            await until(lambda: app.job == SCOPE_JOB, 10, "the scope job", app)
            await until(lambda: "scope window is open" in message(app), 10, "the scope's line", app)
            await asyncio.sleep(0)  # let the child start before it is asked to close
            await press(pilot, "w")
            await until(lambda: message(app).startswith("scope: "), 60, "the scope's summary", app)
            await until(lambda: connected(app), 30, "the board back", app)
            assert "skipped by the display" in message(app)

    asyncio.run(scenario())
