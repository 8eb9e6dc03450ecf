"""The calibration record's one read and one write (calib/record_model.py): typed fields, checked once, and
what the read does not know kept through a write."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hilstation.calib.record_model import CalibrationRecord
from hilstation.errors import UsageError

GOLDEN = Path(__file__).resolve().parents[1] / "loop" / "golden" / "tuned-record.json"


def _record(**extra: object) -> dict[str, object]:
    return {"format": "hilstation.calibration", "version": 1, "device_uid": "ab"} | extra


def test_a_record_read_and_written_again_is_the_same_bytes() -> None:
    text = GOLDEN.read_text()
    record = CalibrationRecord.from_json(json.loads(text), source=str(GOLDEN))
    assert record.device_uid == "c2d34cdf0d5e90dc76b8cf08021df811" and record.parameters["cf_b"] == 0.985
    assert json.dumps(record.to_json(), indent=1) + "\n" == text


def test_keys_a_newer_writer_or_a_user_added_survive_a_read_and_a_write() -> None:
    obj = _record(
        notes="a user's",
        stationary={
            "from_the_future": [1, 2],
            "gyro": {"x": {"bias_dps": 0.01, "new_figure": {"a": 1}}},
            "temperature": None,
        },
        tuning={"winner": {"cf_b": 0.98, "later": True}, "jobs": 2},
    )
    record = CalibrationRecord.from_json(obj, source="r.json")
    assert record.stationary is not None and record.stationary.gyro["x"].bias_dps == 0.01
    assert record.tuning is not None and record.tuning.winner is not None and record.tuning.winner.cf_b == 0.98
    assert record.to_json() == obj  # nothing lost, no null added for what the file did not have


@pytest.mark.parametrize(
    ("obj", "message"),
    [
        (
            _record(stationary={"gyro": {"x": {"bias_dps": "high"}}}),
            "r.json: stationary.gyro.x.bias_dps 'high' is not a number",
        ),
        (
            _record(multi_position={"offset_g": [1, 2]}),
            "r.json: multi_position.offset_g [1, 2] is not a list of 3 numbers",
        ),
        (
            _record(tuning={"winner": {"gyro_avg_len": 2.5}}),
            "r.json: tuning.winner.gyro_avg_len 2.5 is not a whole number",
        ),
        (_record(stationary={"gyro": 5}), "r.json: stationary.gyro is int, not an object of name: value"),
        (_record(board=7), "r.json: board 7 is not a string"),
        (_record(parameters={"cf_b": "0.98"}), "r.json: cf_b = '0.98' is not a number"),
    ],
)
def test_a_field_of_the_wrong_type_is_one_line_naming_the_file_and_key(obj: dict[str, object], message: str) -> None:
    with pytest.raises(UsageError) as caught:
        CalibrationRecord.from_json(obj, source="r.json")
    assert str(caught.value) == message
