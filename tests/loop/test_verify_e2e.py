"""`hilstation verify` and `hilstation capture` against both device implementations over a real pty."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from hilstation.log.reader import load_capture
from tests.conftest import SUMMARY, hilstation
from tests.loop.boards import Board
from tests.loop.conftest import KINDS, TUNED, write_record

pytestmark = [pytest.mark.slow, pytest.mark.waits]  # push and verify against both devices over ptys, in real time


def push_and_verify(board: Board, params: dict[str, object], tmp_path: Path) -> dict[str, Any]:
    """Push these parameters to the board, verify it for 5 s: the verification's JSON, which passed with at
    least 450 samples compared."""
    record = write_record(tmp_path / "pushed.json", params)
    assert hilstation("push", "--port", board.path, "--any-board", str(record), cwd=tmp_path).returncode == 0
    proc = hilstation("verify", "--port", board.path, "--duration", "5s", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    r: dict[str, Any] = json.loads(proc.stdout)
    assert r["passed"] and r["compared"] >= 450
    return r


@pytest.mark.parametrize("kind", KINDS)
def test_verify_passes_on_a_correct_board(kind: str, make_board: Callable[..., Board], tmp_path: Path) -> None:
    r = push_and_verify(make_board(kind), TUNED, tmp_path)
    assert r["parameters"]["cf_b"] == pytest.approx(0.99) and r["parameters"]["accel_median_len"] == 3
    assert r["max_pitch_err_deg"] <= 1e-3 and r["max_roll_err_deg"] <= 1e-3
    SUMMARY.append(
        f"verify on the {kind} board (tuned parameters, 5 s): {r['compared']} samples compared, largest "
        f"difference pitch {r['max_pitch_err_deg']:.1e} / roll {r['max_roll_err_deg']:.1e} deg (tolerance 1e-3)"
    )


@pytest.mark.parametrize("kind", KINDS)
def test_verify_fails_on_a_board_whose_filter_differs(
    kind: str, make_board: Callable[..., Board], tmp_path: Path
) -> None:
    board = make_board(kind, fault_filter=True)
    proc = hilstation("verify", "--port", board.path, "--duration", "3s", cwd=tmp_path)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "FAIL:" in proc.stdout and "beyond the tolerance 0.001 deg" in proc.stdout


@pytest.mark.parametrize("kind", KINDS)
def test_capture_from_each_board(kind: str, make_board: Callable[..., Board], tmp_path: Path) -> None:
    board = make_board(kind)
    out = tmp_path / "run.mcap"
    proc = hilstation("capture", "--port", board.path, "--duration", "5s", "--out", str(out), "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    c = load_capture(out)
    assert 495 <= c.samples.size <= 520
    assert c.lost_samples == 0
    assert c.device["gyro_lsb_per_dps"] == pytest.approx(14.375)


@pytest.mark.parametrize("kind", KINDS)
def test_verify_follows_the_bias_integrator(kind: str, make_board: Callable[..., Board], tmp_path: Path) -> None:
    """fusion 1 pushed with a bias 0.3 deg/s off on Y for the integrator to find: both boards run it as the
    host does, its hidden bias estimate recovered from their angles."""
    params = {**TUNED, "fusion": 1, "cf_ki": 0.5, "gyro_bias_y_dps": TUNED["gyro_bias_y_dps"] + 0.3}
    r = push_and_verify(make_board(kind), params, tmp_path)
    assert r["parameters"]["fusion"] == 1 and r["parameters"]["cf_ki"] == pytest.approx(0.5)
    assert r["max_pitch_err_deg"] <= 1e-3 and r["max_roll_err_deg"] <= 1e-3
    SUMMARY.append(
        f"verify on the {kind} board, fusion 1 (bias integrator, ki 0.5): {r['compared']} samples compared, largest "
        f"difference pitch {r['max_pitch_err_deg']:.1e} / roll {r['max_roll_err_deg']:.1e} deg (tolerance 1e-3)"
    )
