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
