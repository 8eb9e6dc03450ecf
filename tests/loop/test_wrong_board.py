"""A push that loses its link never writes to another board that has the port's name when it comes back.

Two boards on one bench: the pushed board's link drops mid-push, and while it is out its name (a udev-style
symlink) is taken by the other board's pty, as a hub that re-enumerates or a pty number the kernel reuses
gives it. The way back must wait for the pushed board and leave the other one as it was.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from hilstation.device import DeviceError
from tests.conftest import poll_until
from tests.loop.boards import Board
from tests.loop.conftest import KINDS, TUNED, write_record
from tests.loop.test_push_e2e import board_values, push

pytestmark = [pytest.mark.slow, pytest.mark.waits]  # boards over ptys with outages: the full tier

OTHER = {"cf_b": 0.97, "gyro_avg_len": 3}  # the other board's parameters, unlike the pushed board's


@pytest.mark.parametrize("kind", KINDS)
def test_a_device_node_that_goes_away_takes_its_name_with_it(
    kind: str, make_board: Callable[..., Board], tmp_path: Path
) -> None:
    board = make_board(kind, unplug_on="PARAM_GET:1:2")
    first = os.readlink(board.link)
    with pytest.raises(DeviceError):
        board_values(board)  # its PARAM_GET pulls the cable
    poll_until(lambda: not board.link.is_symlink(), 60, "the link to go away with the pty")
    poll_until(board.link.is_symlink, 60, "the link to come back when the outage ends")
    assert os.path.exists(os.readlink(board.link)), first


@pytest.mark.parametrize("kind", KINDS)
def test_a_push_whose_port_name_another_board_took_leaves_that_board_untouched(
    kind: str, make_board: Callable[..., Board], tmp_path: Path
) -> None:
    other = Board("sim", tmp_path / "other", sim_args=("--seed", "7"))
    other.workdir.mkdir()
    other.start()
    try:
        assert push(other, str(write_record(tmp_path / "other.json", OTHER)), cwd=tmp_path)[0] == 0
        other_before = board_values(other)
        board = make_board(kind, unplug_on="PARAM_SET:3:4")
        before = board_values(board)
        record = write_record(tmp_path / "r.json", TUNED)
        proc = subprocess.Popen(
            [sys.executable, "-m", "hilstation", "push", "--port", board.path, "--any-board", str(record)],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        poll_until(lambda: not board.link.is_symlink(), 120, "the pushed board's link to go away")
        board.link.symlink_to(os.readlink(other.link))  # the other board's pty under the pushed board's name
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 6, err
        assert "after reconnecting: the previous parameters were restored" in err or (
            "after reconnecting: the board runs its previous parameters" in err
        ), err
        assert board_values(other) == other_before  # nothing of the failed push reached the other board
        assert board_values(board) == before
    finally:
        other.stop()
