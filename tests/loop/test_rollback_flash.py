"""A rollback survives a power cycle: `push --rollback` saves what it restores (as the TUI's b does), and every
push says, and logs, what the board's flash holds; `--rollback --no-save` restores the live values only and
says plainly that a power cycle brings the flash's values back, which it does. Against both devices."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from hilstation.bench.push import LATEST, PushRequest, push
from tests.conftest import hilstation
from tests.loop.boards import Board
from tests.loop.conftest import KINDS, TUNED, write_record
from tests.loop.test_push_e2e import board_values, expected_bits

pytestmark = pytest.mark.slow  # rollbacks and power cycles against both devices over ptys


def _push(board: Board, *args: str, cwd: Path) -> str:
    proc = hilstation("push", "--port", board.path, "--any-board", *args, cwd=cwd)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc.stdout


def _last_log(cwd: Path) -> dict[str, Any]:
    log = next((cwd / "calibration" / "snapshots").glob("*/push-log.jsonl"))
    return dict(json.loads(log.read_text().splitlines()[-1]))


def _tuned(board: Board) -> bool:
    got = board_values(board)
    return {n: got[n] for n in TUNED} == expected_bits(TUNED)


@pytest.mark.parametrize("kind", KINDS)
def test_a_rollback_is_saved_and_a_power_cycle_keeps_it(
    kind: str, make_board: Callable[..., Board], tmp_path: Path
) -> None:
    board = make_board(kind)
    before = board_values(board)
    record = write_record(tmp_path / "tuned.json", TUNED)
    out = _push(board, str(record), "--save", cwd=tmp_path)
    assert "flash: holds the pushed values (slot " in out
    log = _last_log(tmp_path)
    assert log["saved"] is True and log["flash_slot"] in "AB" and log["save_counter"] >= 1
    out = _push(board, "--rollback", cwd=tmp_path)  # no --save: a rollback saves
    assert "saved to flash slot" in out and "flash: holds the rolled-back values" in out
    assert _last_log(tmp_path)["saved"] is True
    board.restart()  # a power cycle: the board boots from its flash
    assert board_values(board) == before


@pytest.mark.parametrize("kind", KINDS)
def test_a_rollback_without_save_says_what_flash_holds_and_a_power_cycle_brings_it_back(
    kind: str, make_board: Callable[..., Board], tmp_path: Path
) -> None:
    board = make_board(kind)
    record = write_record(tmp_path / "tuned.json", TUNED)
    _push(board, str(record), "--save", cwd=tmp_path)
    out = _push(board, "--rollback", "--no-save", cwd=tmp_path)
    assert "saved to flash" not in out
    line = next(line for line in out.splitlines() if line.startswith("flash: "))
    assert line.startswith(f"flash: NOT saved: it holds other values of {len(TUNED)} parameters (cf_b, ")
    assert "a power cycle or reboot brings the flash's values back" in line
    log = _last_log(tmp_path)
    assert log["saved"] is False and sorted(log["unsaved"]) == sorted(TUNED) and log["rollback"] is True
    assert not _tuned(board)  # the live values are rolled back ...
    board.restart()
    assert _tuned(board)  # ... and, as the line said, a power cycle brings the flash's back
    # a push of what flash already holds, unsaved: the line says flash holds it (read back), nothing to keep
    out = _push(board, "--rollback", "--no-save", cwd=tmp_path)
    out = _push(board, str(record), cwd=tmp_path)
    assert "flash: not saved, but it already holds the pushed values (read back)" in out
    assert _last_log(tmp_path)["unsaved"] == []


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--rollback", "--no-save", "--save"), "--no-save contradicts --save"),
        (("--rollback", "--no-save", "--reboot"), "--no-save contradicts --reboot"),
        (("--no-save",), "--no-save is for --rollback"),
    ],
)
def test_contradicting_save_options_are_refused_in_one_line(
    args: tuple[str, ...], message: str, tmp_path: Path
) -> None:
    proc = hilstation("push", "--port", "/dev/nonexistent-board", *args, cwd=tmp_path)
    assert proc.returncode == 2 and message in proc.stderr and proc.stderr.count("\n") == 1


def test_the_workflow_tells_every_ui_what_flash_holds(tmp_path: Path) -> None:
    """What the TUI's b runs (a rollback with save) and a push without save: PushOutcome.flash is the line."""
    port = f"sim://?speed=max&flash={tmp_path / 'b.flash'}"
    record = write_record(tmp_path / "tuned.json", TUNED)
    pushed = push(PushRequest(port, record=record, root=tmp_path, any_board=True))
    assert pushed.saved is None and sorted(pushed.unsaved) == sorted(TUNED)
    assert pushed.flash.startswith(f"flash: NOT saved: it holds other values of {len(TUNED)} parameters")
    back = push(PushRequest(port, rollback=LATEST, save=True, root=tmp_path))
    assert back.saved is not None and back.unsaved == ()
    assert back.flash.startswith("flash: holds the rolled-back values (slot ")
