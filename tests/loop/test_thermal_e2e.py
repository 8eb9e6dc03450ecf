"""Thermal calibration end to end (issue 35): a chamber run of the simulated ITG-3200 + ADXL345 board is
calibrated with --thermal, the record is pushed and saved to a board of each implementation (the simulator and
the C core's hs_fw_host) running a warm-up or a cooling the fit never saw, and the board's own compensated
output is measured by `hilstation thermal-check`: what is left of the bias' swing over the calibrated range.
The warm-up runs past the calibrated range's top: the board flags it (THERMAL_CLIPPED, STATUS), the capture
notes it and `info` says when, on both boards."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from hilstation.device import DeviceSession
from hilstation.log.reader import load_capture
from hilstation.protocol.messages import SampleFlag, Status, StatusRequest
from tests.conftest import SUMMARY, hilstation, thermal_chamber_capture
from tests.loop.boards import Board
from tests.loop.conftest import KINDS

pytestmark = [pytest.mark.slow]

PROFILE = "itg3200-adxl345"
# the held-out runs: (program, seed, device minutes)
HELD_OUT = {"warmup": ("warmup", 2, 40), "cooling": ("cool", 3, 35)}
FW_SPEED = "150"  # hs_fw_host: device time at 150x the wall clock (a 40 min run in 16 s)


@pytest.fixture(scope="module")
def thermal_record(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The chamber run (heat-cool, 55 min, seed 1) calibrated with --thermal."""
    d = tmp_path_factory.mktemp("chamber")
    cal = hilstation(
        "calibrate", str(thermal_chamber_capture(tmp_path_factory)), "--thermal", "--out", str(d / "rec.json"), cwd=d
    )
    assert cal.returncode == 0, cal.stderr
    assert "the record's parameters turn the board's compensation on" in cal.stdout
    record = json.loads((d / "rec.json").read_text())
    assert record["parameters"]["thermal_enable"] == 1
    assert [a["order"] for a in record["thermal"]["gyro"]["axes"]] == [3, 3, 3]
    return d / "rec.json"


def board_for(kind: str, held_out: str) -> dict[str, object]:
    program, seed, minutes = HELD_OUT[held_out]
    if kind == "sim":
        return {"sim_args": ("--profile", PROFILE, "--thermal", program, "--seed", str(seed), "--speed", "max")}
    return {"sensors": (PROFILE, seed, program, minutes * 6000 + 60_000), "fw_args": ("--speed", FW_SPEED)}


@pytest.mark.parametrize("held_out", list(HELD_OUT))
@pytest.mark.parametrize("kind", KINDS)
def test_the_compensated_board_keeps_a_tenth_of_the_swing_on_a_run_the_fit_never_saw(
    kind: str, held_out: str, thermal_record: Path, make_board: Callable[..., Board], tmp_path: Path
) -> None:
    board = make_board(kind, **board_for(kind, held_out))
    push = hilstation("push", str(thermal_record), "--port", board.path, "--any-board", "--save", cwd=tmp_path)
    assert push.returncode == 0, push.stderr
    minutes = HELD_OUT[held_out][2]
    out = tmp_path / f"{held_out}.mcap"
    cap = hilstation("capture", "--port", board.path, "--duration", f"{minutes}m", "--out", str(out), cwd=tmp_path)
    assert cap.returncode == 0, cap.stderr
    check = hilstation("thermal-check", str(out), "--json", "--max-left", "10", cwd=tmp_path)
    assert check.returncode == 0, check.stdout + check.stderr
    figures = json.loads(check.stdout)
    left = {k: [round(100 * a["left"], 1) for a in figures[k]] for k in ("gyro_dps", "accel_g")}
    raw = {k: [round(a["raw_p2p"], 4) for a in figures[k]] for k in ("gyro_dps", "accel_g")}
    SUMMARY.append(
        f"thermal compensation on {kind}, held-out {held_out}: left of the raw peak-to-peak over "
        f"{figures['bins']} bins, gyro x/y/z {left['gyro_dps']} %, accel {left['accel_g']} % "
        f"(raw p-p {raw['gyro_dps']} deg/s, {raw['accel_g']} g); board vs chain "
        f"{figures['board_agreement_deg']:.1g} deg"
    )
    # (the raw swing: hs_fw_host's run starts when it does, the push taking minutes of its fast device time)
    assert all(a["left"] <= 0.10 and a["raw_p2p"] > 0.6 for a in figures["gyro_dps"]), figures
    assert all(a["left"] <= 0.20 and a["raw_p2p"] > 0.02 for a in figures["accel_g"]), figures
    # the figures are the board's own output: its streamed angles are the compensated chain's
    assert figures["board_agreement_deg"] is not None and figures["board_agreement_deg"] <= 1e-3
    assert figures["bins"] >= 20  # 1 degC bins over most of the range the run covers
    if held_out == "warmup":
        says_it_ran_outside_its_range(board, out, cap.stderr, tmp_path)


def says_it_ran_outside_its_range(board: Board, out: Path, capture_stderr: str, tmp_path: Path) -> None:
    """The warm-up ends above the chamber run's top (45.1 degC): the last minutes are outside, and the capture, its
    summary, info and the board's own counter say so."""
    assert "samples were outside the board's thermal calibration" in capture_stderr
    info = hilstation("info", str(out), "--json", cwd=tmp_path)
    summary = json.loads(info.stdout)
    outside = summary["thermal"]["out_of_cal_samples"]
    # the board's counter since its boot, as of its last STATUS (1 s of device time at most before the end)
    assert outside > 1000 and summary["summary"]["device_out_of_cal"] >= outside - 100
    changes = summary["thermal"]["range_changes"]
    assert changes[0]["outside"] and changes[0]["temp_c"] > 45.0
    # a return counts after 1 s back inside (the reading's noise at the edge would flip it every few samples):
    # each return is followed by 100 samples without THERMAL_CLIPPED, each exit by... an exit
    c = load_capture(out)
    clipped = dict(
        zip(
            c.samples["sample_seq"].tolist(),
            (c.samples["sample_flags"] & int(SampleFlag.THERMAL_CLIPPED) != 0).tolist(),
            strict=True,
        )
    )
    for change in changes:
        seq = change["sample_seq"]
        assert clipped[seq] == change["outside"]
        if not change["outside"] and seq + 100 in clipped:
            assert not any(clipped[seq + k] for k in range(100)), change
    assert [ch["outside"] for ch in changes] == [k % 2 == 0 for k in range(len(changes))]  # exit, return, exit, ...
    text = hilstation("info", str(out), cwd=tmp_path).stdout
    assert f"OUTSIDE THE THERMAL CALIBRATION: {outside} samples" in text
    with DeviceSession(board.path) as s:  # the board's own counter since boot: the capture's and any since
        status = s.request(StatusRequest())
    assert isinstance(status, Status) and status.samples_out_of_cal >= outside
