"""The workflow layer on its own: typed results, progress, and cancellation that leaves files and the board
consistent (against the simulated board in this process)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hilstation.bench.board import BoardLink
from hilstation.bench.calibrate import CalibrateRequest, calibrate
from hilstation.bench.capture import CaptureRequest, capture
from hilstation.bench.progress import Cancel, CancelledError, Step
from hilstation.bench.push import PushRequest, push
from hilstation.bench.tune import TuneRequest, tune
from hilstation.calib.record_format import RECORD_FORMAT, RECORD_VERSION
from hilstation.errors import UsageError
from hilstation.log.reader import load_capture
from hilstation.protocol import SCHEMA_HASH

ROOT = Path(__file__).resolve().parents[2]
TEN_MIN = ROOT / "sample_logs" / "paper-10min.mcap"


def sim(name: str) -> str:
    return f"sim://{name}?profile=paper&seed=4&speed=max&flash=none"


def test_a_cancelled_capture_is_a_complete_file_with_everything_received(tmp_path: Path) -> None:
    token, steps = Cancel(), []

    def progress(step: Step) -> None:
        steps.append(step)
        if step.figures.get("device_s", 0) > 30:
            token.cancel()

    out = tmp_path / "run.mcap"
    result = capture(CaptureRequest(sim("wf-capture"), out, duration_s=3600), progress, token)
    assert result.reason == "interrupted" and 3000 < result.samples < 360_000
    c = load_capture(out)
    assert c.samples.size == result.samples and c.lost_samples == result.lost == 0 and not c.truncated
    fractions = [s.fraction for s in steps if s.fraction is not None]
    assert fractions == sorted(fractions) and 0 < fractions[-1] < 1


def test_a_capture_that_would_overwrite_is_refused_before_the_port_is_opened(tmp_path: Path) -> None:
    out = tmp_path / "kept.mcap"
    out.write_bytes(b"precious")
    with pytest.raises(UsageError, match="exists; choose another name"):
        capture(CaptureRequest("/dev/hilstation-no-such-port", out, duration_s=10))
    assert out.read_bytes() == b"precious"


def _record(tmp_path: Path) -> Path:
    record = tmp_path / "record.json"
    params = {"cf_b": 0.99, "accel_avg_len": 9}
    record.write_text(
        json.dumps(
            {
                "format": RECORD_FORMAT,
                "version": RECORD_VERSION,
                "parameter_schema_hash": f"0x{SCHEMA_HASH:08X}",
                "parameters": params,
            }
        )
    )
    return record


def _board(port: str) -> dict[str, str]:
    link = BoardLink(port)
    try:
        link.open()
        return {r.name: r.value for r in link.parameters().rows}
    finally:
        link.close()


def test_a_push_cancelled_before_the_transaction_writes_nothing_anywhere(tmp_path: Path) -> None:
    port = sim("wf-push-before")
    before = _board(port)
    token, steps = Cancel(), []

    def progress(step: Step) -> None:
        steps.append(step)
        if step.stage == "plan":
            token.cancel()

    with pytest.raises(CancelledError, match="before the push: nothing was written"):
        push(PushRequest(port, record=_record(tmp_path), root=tmp_path / "cal"), progress, token)
    assert _board(port) == before
    assert not (tmp_path / "cal").exists()  # no snapshot, no log line


def test_a_push_cancelled_after_the_commit_says_so_in_the_log_and_leaves_a_rollback_point(tmp_path: Path) -> None:
    port = sim("wf-push-after")
    token = Cancel()

    def progress(step: Step) -> None:
        if step.stage == "generation" and step.lasting:
            token.cancel()  # the new values are proven; the save is what is skipped

    with pytest.raises(CancelledError, match="after the push, before saving"):
        push(PushRequest(port, record=_record(tmp_path), root=tmp_path / "cal", save=True), progress, token)
    after = _board(port)
    assert after["cf_b"] == "0.99" and after["accel_avg_len"] == "9"
    uid_dir = next((tmp_path / "cal" / "snapshots").iterdir())
    assert len(list(uid_dir.glob("*-before-push.json"))) == 1
    log = [json.loads(line) for line in (uid_dir / "push-log.jsonl").read_text().splitlines()]
    assert log[-1]["outcome"].startswith("stopped: cancelled: after the push, before saving")


def test_the_push_reports_the_lines_the_cli_prints_in_order(tmp_path: Path) -> None:
    lines: list[str] = []
    outcome = push(
        PushRequest(sim("wf-push-lines"), record=_record(tmp_path), root=tmp_path / "cal"),
        lambda s: lines.append(s.message) if s.lasting else None,
    )
    assert outcome.generation == outcome.plan.before.generation + 1
    assert lines[1].endswith("2 of 2 differ")
    assert [line.split(" ")[0] for line in lines[-5:]] == ["committed", "read", "samples", "flash:", "logged"]
    assert lines[-2] == outcome.flash and outcome.flash.startswith("flash: NOT saved: it holds other values of 2")


def test_cancelled_tune_and_calibrate_leave_the_record_as_it_was(tmp_path: Path) -> None:
    record = tmp_path / "calibration" / "r.json"
    token = Cancel()

    def stop_at_search(step: Step) -> None:
        if step.stage == "search":
            token.cancel()

    with pytest.raises(CancelledError, match="nothing was written"):
        tune(TuneRequest(TEN_MIN, record=record, jobs=1), stop_at_search, token)
    assert not record.exists()
    token = Cancel()

    def stop_at_estimate(step: Step) -> None:
        if step.stage == "estimate":
            token.cancel()

    with pytest.raises(CancelledError, match="nothing was written"):
        calibrate(CalibrateRequest(TEN_MIN, out=record), stop_at_estimate, token)
    assert not record.exists()
    done = calibrate(CalibrateRequest(TEN_MIN, out=record))
    assert done.record_path == record and json.loads(record.read_text())["parameters"]["gyro_bias_x_dps"] == (
        pytest.approx(done.stationary.gyro[0].bias_dps)  # type: ignore[union-attr]
    )


def test_tune_wants_a_minute_of_device_time_and_counts_what_the_board_dropped_as_time(tmp_path: Path) -> None:
    short = tmp_path / "short.mcap"
    capture(CaptureRequest(sim("wf-short"), short, duration_s=59))
    with pytest.raises(UsageError, match=r"holds 5900 samples \(59\.0 s\); tuning wants at least a minute"):
        tune(TuneRequest(short, record=tmp_path / "r.json", jobs=1))
    assert not (tmp_path / "r.json").exists()
    # a minute on a noisy link: samples lost on the way still count as device time (the board ran a minute)
    lossy = tmp_path / "lossy.mcap"
    result = capture(CaptureRequest(f"{sim('wf-lossy')}&corrupt=5e-4", lossy, duration_s=60))
    assert result.lost > 0 and result.samples + result.lost == 6000
    done = tune(TuneRequest(lossy, record=tmp_path / "r.json", jobs=1))
    assert done.summary["combinations"] > 0 and (tmp_path / "r.json").exists()


def test_a_reboot_whose_ack_is_lost_is_still_recognised_by_the_new_run(tmp_path: Path) -> None:
    """The link drops the moment REBOOT arrives (the board reboots, its ACK is lost, the USB port comes back
    0.5 s later): the push waits for the new run instead of failing on the missing ACK."""
    port = f"sim://wf-reboot?profile=paper&seed=4&speed=4&flash={tmp_path / 'b.flash'}&unplug_on=REBOOT:1:0.5"
    outcome = push(PushRequest(port, record=_record(tmp_path), root=tmp_path / "cal", save=True, reboot=True))
    assert outcome.reboot_s is not None and outcome.saved is not None
    board = _board(port)
    assert board["cf_b"] == "0.99" and board["accel_avg_len"] == "9"  # loaded from flash by the new run
