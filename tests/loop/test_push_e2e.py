"""`hilstation push` end to end over a real pty, against both device implementations."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from hilstation.device import DeviceSession, PushError
from hilstation.device.params import read_values
from hilstation.device.push import apply_changes
from hilstation.protocol import PARAM_SPECS, PARAMS_BY_NAME, to_bits
from hilstation.push.plan import Change
from tests.conftest import hilstation
from tests.loop.boards import Board
from tests.loop.conftest import KINDS, TUNED, write_record

# push against both devices over ptys, faults and reconnects included
pytestmark = [pytest.mark.slow, pytest.mark.waits]


def push(board: Board, *args: str, cwd: Path) -> tuple[int, str, str]:
    proc = hilstation("push", "--port", board.path, "--any-board", *args, cwd=cwd)
    return proc.returncode, proc.stdout, proc.stderr


def board_values(board: Board) -> dict[str, int]:
    with DeviceSession(board.path) as s:
        v = read_values(s)
    return {spec.name: v.bits[spec.id] for spec in PARAMS_BY_NAME.values()}


def expected_bits(params: dict[str, object]) -> dict[str, int]:
    return {n: to_bits(PARAMS_BY_NAME[n].type, v) for n, v in params.items()}  # type: ignore[arg-type]


@pytest.mark.parametrize("kind", KINDS)
def test_full_push_with_readback_save_and_reboot(kind: str, make_board: Callable[..., Board], tmp_path: Path) -> None:
    board = make_board(kind)
    record = write_record(tmp_path / "tuned.json", TUNED)
    rc, out, err = push(board, str(record), "--save", "--reboot", cwd=tmp_path)
    assert rc == 0, err
    assert f"{len(TUNED)} of {len(TUNED)} differ" in out
    assert re.search(r"committed 11 parameters in one step: generation (\d+) -> (\d+)", out)
    assert f"read back bit for bit: all {len(PARAM_SPECS)} parameters as expected" in out
    assert "samples carry generation" in out
    assert "saved to flash slot" in out and f"read back after reboot: all {len(PARAM_SPECS)}" in out
    got = board_values(board)
    assert {n: got[n] for n in TUNED} == expected_bits(TUNED)
    # the rollback point and the log hold the values from before
    snaps = list((tmp_path / "calibration" / "snapshots").glob("*/*-before-push.json"))
    assert len(snaps) == 1
    snap = json.loads(snaps[0].read_text())
    assert snap["parameters"]["cf_b"] == pytest.approx(0.985) and snap["parameters"]["gyro_avg_len"] == 5
    log = (snaps[0].parent / "push-log.jsonl").read_text().splitlines()
    assert json.loads(log[-1])["outcome"] == "ok"
    # a power cycle of the whole device process: the values come back from its flash file
    board.restart()
    got = board_values(board)
    assert {n: got[n] for n in TUNED} == expected_bits(TUNED)
    rc, out, _ = push(board, str(record), "--dry-run", cwd=tmp_path)
    assert rc == 0 and "0 of 11 differ" in out


@pytest.mark.parametrize("kind", KINDS)
def test_dry_run_writes_nothing(kind: str, make_board: Callable[..., Board], tmp_path: Path) -> None:
    board = make_board(kind)
    before = board_values(board)
    rc, out, _ = push(board, str(write_record(tmp_path / "r.json", TUNED)), "--dry-run", cwd=tmp_path)
    assert rc == 0
    assert re.search(r"cf_b\s+0\.985\s+0\.99\s", out)  # the diff: current, new
    assert "dry run: nothing was written" in out
    assert board_values(board) == before
    assert not (tmp_path / "calibration" / "snapshots").exists()


@pytest.mark.parametrize(
    ("params", "extra", "message"),
    [
        ({"cf_b": 1.5}, {}, "cf_b = 1.5 is outside [0, 0.9999]"),
        ({"gyro_avg_len": 65}, {}, "gyro_avg_len = 65 is outside [1, 64] samples"),
        ({"base_rate_hz": 500}, {}, "base_rate_hz is read-only on the board"),
        ({"gyro_avg_len": 2.5}, {}, "gyro_avg_len: 2.5 is not an integer"),
        ({"cf_gain": 0.9}, {}, "unknown parameter 'cf_gain'"),
        ({"cf_b": 0.98}, {"parameter_schema_hash": "0x12345678"}, "made for parameter schema 0x12345678"),
    ],
)
def test_host_refuses_before_opening_the_port(
    params: dict[str, object], extra: dict[str, object], message: str, tmp_path: Path
) -> None:
    record = write_record(tmp_path / "bad.json", params, **extra)
    proc = hilstation("push", "--port", "/dev/nonexistent-board", str(record), cwd=tmp_path)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr and "nonexistent" not in proc.stderr  # the port was never opened


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(
    ("name", "bits", "code"),
    [
        ("cf_b", to_bits(PARAMS_BY_NAME["cf_b"].type, 1.5), "OUT_OF_RANGE"),
        ("gyro_median_len", 32, "OUT_OF_RANGE"),
        ("base_rate_hz", 500, "READ_ONLY"),
    ],
)
def test_the_board_refuses_too_and_the_host_reports_its_result_code(
    kind: str, name: str, bits: int, code: str, make_board: Callable[..., Board]
) -> None:
    """What a host with a stale schema check would send: the board's own validation answers."""
    board = make_board(kind)
    spec = PARAMS_BY_NAME[name]
    with DeviceSession(board.path) as s:
        before = read_values(s)
        ok_first = Change(PARAMS_BY_NAME["cf_b"], before.bits[1], to_bits(PARAMS_BY_NAME["cf_b"].type, 0.99))
        changes = (ok_first, Change(spec, before.bits[spec.id], bits))
        with pytest.raises(PushError, match=f"the board refused {name} = .*: {code}.*previous parameters"):
            apply_changes(s, changes, lambda _line: None)
        after = read_values(s)
    assert after.bits == before.bits  # the staged cf_b was discarded with the transaction
    assert after.generation == before.generation


@pytest.mark.parametrize("kind", KINDS)
def test_disconnect_in_the_middle_leaves_the_old_parameters(
    kind: str, make_board: Callable[..., Board], tmp_path: Path
) -> None:
    # the link drops right after the board receives the 3rd PARAM_SET (its reply is lost with the link)
    board = make_board(kind, unplug_on="PARAM_SET:3:1.5")
    before = board_values(board)
    rc, out, err = push(board, str(write_record(tmp_path / "r.json", TUNED)), "--save", cwd=tmp_path)
    assert rc == 6, out + err
    assert "nothing was committed: the board stays on its previous parameters" in err
    assert "after reconnecting: the board runs its previous parameters" in err
    assert board_values(board) == before
    log = next((tmp_path / "calibration" / "snapshots").glob("*/push-log.jsonl")).read_text().splitlines()
    assert json.loads(log[-1])["outcome"].startswith("failed: PARAM_SET")
    # and a push right after succeeds: the failed push's transaction was aborted on reconnect
    rc, out, err = push(board, str(write_record(tmp_path / "r.json", TUNED)), cwd=tmp_path)
    assert rc == 0, err
    assert "another transaction is open" not in out


@pytest.mark.parametrize("kind", KINDS)
def test_rollback_restores_the_snapshot(kind: str, make_board: Callable[..., Board], tmp_path: Path) -> None:
    board = make_board(kind)
    first = {"cf_b": 0.98, "gyro_avg_len": 3}
    assert push(board, str(write_record(tmp_path / "a.json", first)), cwd=tmp_path)[0] == 0
    after_first = board_values(board)
    assert push(board, str(write_record(tmp_path / "b.json", TUNED)), "--save", cwd=tmp_path)[0] == 0
    assert board_values(board) != after_first
    rc, out, err = push(board, "--rollback", "--save", cwd=tmp_path)
    assert rc == 0, err
    assert "rollback to" in out and "-before-push.json" in out
    assert board_values(board) == after_first
    # rolling back again goes to the same point (the rollback's own snapshot is not a push's)
    rc, out, _ = push(board, "--rollback", "--dry-run", cwd=tmp_path)
    writable = sum(1 for spec in PARAM_SPECS if not spec.read_only)
    assert rc == 0 and f"0 of {writable} differ" in out


def test_reboot_needs_save(tmp_path: Path) -> None:
    proc = hilstation("push", "--port", "sim://", "--reboot", cwd=tmp_path)
    assert proc.returncode == 2 and "--reboot without --save" in proc.stderr


@pytest.mark.parametrize("kind", KINDS)
def test_a_lost_save_answer_puts_the_board_and_its_flash_back(
    kind: str, make_board: Callable[..., Board], tmp_path: Path
) -> None:
    # the board saved the new set but its answer was lost with the link: the push fails, so the board and its
    # flash go back to the previous set, read back after reconnecting (issue 14: a bare link message, the new
    # set left in flash)
    board = make_board(kind, unplug_on="SAVE:1:1.5")
    before = board_values(board)
    rc, out, err = push(board, str(write_record(tmp_path / "r.json", TUNED)), "--save", cwd=tmp_path)
    assert rc == 6, out + err
    assert err.count("\n") == 1 and err.startswith("hilstation: error: SAVE failed (")
    assert f"after reconnecting: the previous parameters were restored (all {len(PARAM_SPECS)} read back)" in err
    assert "its flash had been written with the new set and was saved back to them (read back)" in err
    assert board_values(board) == before
    board.restart()  # a power cycle: what flash holds is what the board boots with
    assert board_values(board) == before


@pytest.mark.parametrize("kind", KINDS)
def test_a_lost_transaction_start_reconnects_and_says_what_the_board_runs(
    kind: str, make_board: Callable[..., Board], tmp_path: Path
) -> None:
    board = make_board(kind, unplug_on="TXN_BEGIN:1:1.5")
    before = board_values(board)
    rc, out, err = push(board, str(write_record(tmp_path / "r.json", TUNED)), "--save", cwd=tmp_path)
    assert rc == 6, out + err
    assert err.count("\n") == 1 and "the push failed before its commit (" in err
    assert f"after reconnecting: the board runs its previous parameters (all {len(PARAM_SPECS)} read back)" in err
    assert "its flash was not written (no SAVE was sent)" in err
    assert board_values(board) == before


def test_a_power_cut_during_save_says_the_board_restarted_on_its_previous_set(
    make_board: Callable[..., Board], tmp_path: Path
) -> None:
    board = make_board("sim", sim_args=("--power-cut-on-save", "1"))
    before = board_values(board)
    rc, out, err = push(board, str(write_record(tmp_path / "r.json", TUNED)), "--save", cwd=tmp_path)
    assert rc == 6, out + err
    assert err.count("\n") == 1 and "the board restarted during SAVE" in err
    n = len(PARAM_SPECS)
    assert f"the board runs its previous parameters (all {n} read back), and its flash holds them (read back)" in err
    assert board_values(board) == before


def test_push_save_reboot_on_a_1_0_board(make_board: Callable[..., Board], tmp_path: Path) -> None:
    """A board still on protocol 1.0: no boot_id, and it answers for a few ms after its REBOOT ACK. The push
    tells its new boot by the frame counter and uptime, and the saved values come back."""
    board = make_board("sim", sim_args=("--protocol", "1.0"))
    with DeviceSession(board.path) as s:
        assert (s.info.proto_minor, s.info.boot_id, s.info.uptime_ms) == (0, 0, 0)
    record = write_record(tmp_path / "tuned.json", TUNED)
    rc, out, err = push(board, str(record), "--save", "--reboot", cwd=tmp_path)
    assert rc == 0, err
    assert f"read back after reboot: all {len(PARAM_SPECS)}" in out
    got = board_values(board)
    assert {n: got[n] for n in TUNED} == expected_bits(TUNED)
