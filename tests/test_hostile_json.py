"""Hostile JSON and TOML through every reader of a user's file (issue 31, point 4): one line, exit 2.

Python's json and tomllib recurse once a nesting level, so a record nested a thousand deep raised
RecursionError (no `except ValueError` catches it): a traceback in export and push. The class tested here:
deep nesting (of lists and of objects, at the top and inside a good record), numbers past a float or past
Python's 4,300-digit integer limit, NaN and Infinity literals, and a top level that is not an object; through
export, push (a record and a rollback snapshot), tune (a record and a grid), calibrate (the record it updates),
report and sensor-feed (a sensor profile). Run in-process: main() re-raises anything that is not a
HilstationError, so a traceback fails the test.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hilstation.cli.main import main
from hilstation.protocol import SCHEMA_HASH
from tests.sample_logs import PAPER_10MIN
from tests.test_bad_records import GOOD

GOOD_TEXT = json.dumps(GOOD)


def deep(depth: int, kind: str) -> str:
    return ("[" * depth + "]" * depth) if kind == "list" else ('{"a":' * depth + "1" + "}" * depth)


@st.composite
def hostile_json(draw: st.DrawFn) -> str:
    """A JSON text a user's file might hold and a parser must refuse in one line, or accept for the content
    check to judge."""
    part = draw(
        st.one_of(
            st.builds(
                deep, st.sampled_from([65, 900, 998, 1_000, 5_000, 100_000]), st.sampled_from(["list", "object"])
            ),
            st.sampled_from(["1e999", "-1e999", "9" * 5_000, "-" + "9" * 4_301, "1" + "0" * 400, "NaN", "Infinity"]),
            st.sampled_from(["[]", '"record"', "5", "null", "true", '[{"format": "hilstation.calibration"}]']),
        )
    )
    where = draw(st.sampled_from(["top", "record key", "parameter", "stationary"]))
    if where == "top":
        return part
    if where == "parameter":
        return GOOD_TEXT[:-2] + f', "cf_b": {part}}}}}'
    key = "notes" if where == "record key" else "stationary"
    return GOOD_TEXT[:-1] + f', "{key}": {part}}}'


@st.composite
def hostile_toml(draw: st.DrawFn) -> str:
    depth = draw(st.sampled_from([65, 900, 998, 1_000, 5_000, 100_000]))
    return draw(
        st.sampled_from(
            [
                "b = " + "[" * depth + "]" * depth + "\n",
                "b = [0.98]\n" + "x = " + "{a = " * depth + "1" + "}" * depth + "\n",
                "b = [1e999]\n",
                "b = [nan]\n",
                "b = " + "9" * 5_000 + "\n",
            ]
        )
    )


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(argv)
    return code, capsys.readouterr().err


def _one_line_or_success(code: int, err: str, name: str) -> None:
    if code == 0:
        return
    # refused (2); a record that passed reaches the missing port (3)
    assert code == 2 or (name.startswith("push") and code == 3 and "nonexistent" in err), (name, code, err)
    assert err.count("\n") == 1 and err.startswith("hilstation: error:"), (name, err)
    assert "RecursionError" not in err and "Traceback" not in err


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=hostile_json())
def test_hostile_json_in_a_record_or_snapshot_is_one_line_for_every_reader(
    text: str, tmp_path_factory: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]
) -> None:
    tmp = tmp_path_factory.mktemp("json")
    record = tmp / "record.json"
    snapshot = tmp / "snap.json"
    for path in (record, snapshot):
        path.write_text(text)
    grid = tmp / "grid.toml"  # one combination: a record that passes is tuned in a moment
    grid.write_text(
        "b = [0.98]\ngyro_median_len = [1]\ngyro_avg_len = [1]\naccel_median_len = [1]\naccel_avg_len = [1]\n"
    )
    commands = {
        "export json": ["export", str(record), "--format", "json", "-o", str(tmp / "out.json")],
        "export c": ["export", str(record), "--format", "c-header", "-o", str(tmp / "out.h")],
        "push": ["push", "--port", "/dev/nonexistent-board", str(record)],
        "push rollback": ["push", "--port", "/dev/nonexistent-board", "--rollback", str(snapshot)],
        "tune": ["tune", str(PAPER_10MIN), "--record", str(record), "--grid", str(grid), "--json"],
        "calibrate": ["calibrate", str(PAPER_10MIN), "--out", str(record)],
        "report": ["report", str(record), "-o", str(tmp / "page.html")],
    }
    for name, argv in commands.items():
        code, err = _run(argv, capsys)
        _one_line_or_success(code, err, name)
        for path in (record, snapshot):
            path.write_text(text)  # what a command that passed wrote into it, undone for the next


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=hostile_toml())
def test_hostile_toml_in_a_grid_or_a_sensor_profile_is_one_line(
    text: str, tmp_path_factory: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]
) -> None:
    tmp = tmp_path_factory.mktemp("toml")
    (tmp / "grid.toml").write_text(text)
    (tmp / "prof.toml").write_text(text)
    record = tmp / "record.json"
    record.write_text(GOOD_TEXT)
    commands = {
        "tune grid": ["tune", str(PAPER_10MIN), "--record", str(record), "--grid", str(tmp / "grid.toml")],
        "sensor-feed profile": [
            "sensor-feed",
            str(tmp / "f.bin"),
            "--profile",
            str(tmp / "prof.toml"),
            "--duration",
            "1s",
        ],
    }
    for name, argv in commands.items():
        code, err = _run(argv, capsys)
        assert code == 2, (name, code, err)
        _one_line_or_success(code, err, name)


def test_a_record_nested_too_deeply_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    record = tmp_path / "record.json"
    record.write_text(GOOD_TEXT[:-1] + f', "notes": {deep(100_000, "list")}}}')
    code, err = _run(["export", str(record), "--format", "json"], capsys)
    assert code == 2 and err == (
        f"hilstation: error: {record} is not a calibration record (JSON nested more than 64 levels deep)\n"
    )
    assert f"0x{SCHEMA_HASH:08X}" in GOOD_TEXT


def test_nesting_is_counted_to_its_deepest_branch_without_recursion() -> None:
    """The depth check itself: the deepest branch counts, however wide the shallow ones, and a value nested far
    past the interpreter's recursion limit is counted (to just past the limit) without a RecursionError."""
    from hilstation.user_files import MAX_DEPTH, nesting_depth

    assert [nesting_depth(v) for v in (1, "x", [], {}, [1, 2], {"a": [{"b": [3]}]}, [[], [[[]]]])] == [
        0,
        0,
        1,
        1,
        1,
        4,
        4,
    ]
    very_deep: list[object] = []
    for _ in range(50_000):
        very_deep = [very_deep]
    assert nesting_depth(very_deep) == MAX_DEPTH + 1
    assert nesting_depth(json.loads(deep(MAX_DEPTH, "object"))) == MAX_DEPTH
