"""The TUI's connect gets the session's check of what a board claims (issue 31, 5-9): refused on screen."""

from __future__ import annotations

import asyncio

import pytest

from hilstation.tui.app import BenchApp
from tests.tui.helpers import message, press, text, until


@pytest.mark.parametrize(
    ("lie", "refusal"),
    [
        ("info.sample_period_us=0", "sample_period_us = 0:"),
        ("info.gyro_lsb_per_dps=nan", "gyro_lsb_per_dps = nan:"),
        ("info.param_count=40", "param_count = 40:"),
    ],
)
def test_a_board_that_claims_what_it_cannot_mean_is_refused_on_screen(lie: str, refusal: str) -> None:
    async def scenario() -> None:
        app = BenchApp(f"sim://?speed=max&flash=none&{lie}")
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: "cannot connect" in message(app), what="the refusal", app=app)
            assert refusal in message(app).replace("\n", " ")
            assert app.link is None and "not connected" in text(app, "#device")
            await press(pilot, "q")

    asyncio.run(scenario())


def test_a_stream_fault_is_said_when_the_next_action_finds_the_link_dead() -> None:
    """A board whose sample_seq jumps past what its clock allows: the session refuses the stream; the next
    action that needs the board says why the link died (the fault, with the field), not only 'not connected'."""

    async def scenario() -> None:
        # speed=max: the board's time runs as the host reads, so the jump comes at 2 s of a stream that has begun
        # (in real time a slow start-up could begin streaming after it, and a first sample cannot be judged)
        app = BenchApp("sim://?speed=max&flash=none&seq_jump=2:1000000")
        async with app.run_test(size=(120, 40)) as pilot:
            await until(lambda: app.link is not None and not app.link.alive, 60, "the stream fault", app=app)
            await press(pilot, "3", "r")  # Capture: record
            await until(lambda: "link to" in message(app), what="the refusal", app=app)
            said = message(app).replace("\n", " ")
            assert "not connected (the link to sim://" in said and "sample_seq" in said and "stream fault" in said
            await press(pilot, "q")

    asyncio.run(scenario())
