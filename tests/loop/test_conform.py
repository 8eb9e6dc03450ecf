"""`hilstation protocol conform` against both devices over real ptys: every rule of PROTOCOL.md 1.1 that it
checks holds on the simulated board and on the C firmware core, and the REBOOT race fails on a 1.0 board."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from hilstation.bench.conform import rule_names, run_conformance
from tests.conftest import SUMMARY
from tests.loop.boards import Board

# every rule of `protocol conform` on both devices, the timeouts waited out: once per device, on one worker
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("conform")]


SPEED = "8"  # device time 8x the wall clock: the 5 s transaction timeout and the STATUS periods pass sooner
RESULTS: dict[str, dict[str, Any]] = {}


def _conform(board: Board) -> dict[str, Any]:
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", "protocol", "conform", "--port", board.path, "--json"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    report = json.loads(proc.stdout)
    assert proc.returncode == (0 if report["passed"] else 1), proc.stderr
    assert proc.stderr == ""  # piped: no progress line
    return report


@pytest.fixture(scope="module", params=["sim", "fw-host"])
def report(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    kind = request.param
    if kind not in RESULTS:
        binary = request.getfixturevalue("fw_host_binary") if kind == "fw-host" else None
        board = Board(
            kind,
            tmp_path_factory.mktemp(f"conform-{kind}"),
            fw_host=binary,
            sim_args=("--speed", SPEED),
            fw_args=("--speed", SPEED),
        )
        board.start()
        try:
            RESULTS[kind] = _conform(board)
        finally:
            board.stop()
        rules = RESULTS[kind]["rules"]
        held = sum(r["passed"] for r in rules)
        SUMMARY.append(f"protocol conform on the {kind} board: {held} of {len(rules)} rules hold")
    return RESULTS[kind]


@pytest.mark.parametrize("rule", rule_names())
def test_every_rule_holds_on_both_devices(report: dict[str, Any], rule: str) -> None:
    outcome = next(r for r in report["rules"] if r["rule"] == rule)
    assert outcome["passed"], f"{report['board']}: {rule}: {outcome['detail']}"


def test_the_board_is_left_with_its_parameters(report: dict[str, Any]) -> None:
    assert report["restored"].startswith("parameters put back as found and saved")


def test_the_reboot_race_fails_on_a_1_0_board() -> None:
    """A 1.0 firmware answers for a few ms after its REBOOT ACK and names no boot: what 1.1 fixed."""
    old = run_conformance("sim://?name=conform-1-0&flash=none&protocol=1.0", only=("handshake", "reboot"))
    outcome = {o.rule.name: o for o in old.outcomes}
    assert (old.info.proto_minor, old.info.boot_id) == (0, 0)
    assert not outcome["reboot"].passed
    assert "the old boot went on answering" in outcome["reboot"].detail
    assert not outcome["handshake"].passed and "boot_id" in outcome["handshake"].detail
    today = run_conformance("sim://?name=conform-1-1&flash=none", only=("handshake", "reboot"))
    assert today.passed, [o.detail for o in today.outcomes]


def test_an_unknown_rule_is_a_usage_error(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", "protocol", "conform", "--port", "sim://", "--only", "nonsense"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "unknown rule nonsense" in proc.stderr
