"""Bad calibration records through every command that reads one (issue 14): one line, exit 2, nothing written.

push, export and tune read a record through one check (hilstation/calib/record_check.py, run by
read_record); these are the inputs an independent check found tracebacks or wrong acceptance on, and a
hypothesis fuzz of generated records through the same commands, run in-process for speed (main() re-raises
anything that is not a HilstationError, so a traceback would fail the test).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hilstation.cli.main import main
from hilstation.protocol import SCHEMA_HASH

ROOT = Path(__file__).resolve().parents[1]
CAPTURE = ROOT / "sample_logs" / "paper-10min.mcap"
GOOD: dict[str, Any] = {
    "format": "hilstation.calibration",
    "version": 1,
    "device_uid": "0123456789abcdef0123456789abcdef",
    "parameter_schema_hash": f"0x{SCHEMA_HASH:08X}",
    "parameters": {"gyro_bias_x_dps": 0.01, "cf_b": 0.98},
}


def _json(**change: Any) -> bytes:
    record = {k: v for k, v in (GOOD | change).items() if v is not ...}
    return json.dumps(record).encode()


BAD: dict[str, tuple[bytes, str]] = {
    "an MCAP passed by mistake": (CAPTURE.read_bytes()[:4096], "not UTF-8 text"),
    "UTF-16 JSON": (json.dumps(GOOD).encode("utf-16"), "not UTF-8 text"),
    "random bytes": (bytes(range(256)) * 4, "not UTF-8 text"),
    "not JSON": (b"format = 'hilstation.calibration'\n", "not JSON"),
    "a JSON list": (b"[1, 2, 3]", "is not a calibration record"),
    "parameters a list": (_json(parameters=[1, 2]), "parameters is list"),
    "another schema": (_json(parameter_schema_hash="0xDEADBEEF"), "made for parameter schema 0xDEADBEEF"),
    "no schema hash": (_json(parameter_schema_hash=...), "no parameter_schema_hash"),
    "schema hash not hex": (_json(parameter_schema_hash="soon"), "is not 0x and 8 hex digits"),
    "version 99": (_json(version=99), "version 99 record"),
    "version a string": (_json(version="1"), "is not a record version"),
    "no version": (_json(version=...), "is not a record version"),
    "a NaN bias": (_json(parameters={"gyro_bias_x_dps": math.nan}), "gyro_bias_x_dps = nan is not a finite number"),
    "an infinite b": (_json(parameters={"cf_b": math.inf}), "cf_b = inf is not a finite number"),
    "a string value": (_json(parameters={"cf_b": "0.98"}), "is not a number"),
    "device uid a number": (_json(device_uid=5), "device_uid 5 is not a string"),
    "stationary a string": (_json(stationary="yes"), "stationary is str"),
}


def _commands(record: Path, tmp: Path) -> dict[str, list[str]]:
    return {
        "export": ["export", str(record), "--format", "c-header", "-o", str(tmp / "out.h")],
        "push": ["push", "--port", "/dev/nonexistent-board", str(record)],
        "tune": ["tune", str(CAPTURE), "--record", str(record), "--json"],
    }


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(argv)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("command", ["export", "push", "tune"])
@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_record_is_one_line_and_exit_2_with_nothing_written(
    case: str, command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data, message = BAD[case]
    record = tmp_path / "record.json"
    record.write_bytes(data)
    code, err = _run(_commands(record, tmp_path)[command], capsys)
    assert code == 2, err
    assert err.count("\n") == 1 and message in err, err
    assert "nonexistent" not in err  # push refused before opening the port
    assert record.read_bytes() == data  # tune did not write its result into it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["record.json"]  # export wrote no header


def test_the_good_record_passes_the_same_check(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    record = tmp_path / "record.json"
    record.write_bytes(_json())
    code, err = _run(_commands(record, tmp_path)["export"], capsys)
    assert code == 0, err
    header = (tmp_path / "out.h").read_text()
    assert f"HS_EXPORT_SCHEMA_HASH 0x{SCHEMA_HASH:08X}u" in header and "cf_b = 0.98" in header


JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner, max_size=4),
    max_leaves=12,
)
KEYS = st.sampled_from([*GOOD, "stationary", "multi_position", "tuning", "updated_utc"])
PARAM_NAMES = st.sampled_from(["gyro_bias_x_dps", "cf_b", "accel_avg_len", "gyro_med_len", "nope", ""])


@st.composite
def records(draw: st.DrawFn) -> bytes:
    """A good record with some keys replaced by any JSON, some parameters by any JSON, or any JSON at all."""
    kind = draw(st.sampled_from(["mutated", "parameters", "anything"]))
    if kind == "anything":
        return json.dumps(draw(JSON)).encode()
    record = dict(GOOD)
    if kind == "mutated":
        for key in draw(st.lists(KEYS, min_size=1, max_size=3)):
            record[key] = draw(JSON)
    else:
        record["parameters"] = draw(st.dictionaries(PARAM_NAMES, JSON, max_size=4))
    return json.dumps(record).encode()


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=records())
def test_generated_bad_records_never_give_a_traceback(
    data: bytes, tmp_path_factory: pytest.TempPathFactory, capsys: pytest.CaptureFixture[str]
) -> None:
    tmp = tmp_path_factory.mktemp("fuzz")
    record = tmp / "record.json"
    record.write_bytes(data)
    grid = tmp / "grid.toml"  # one combination: a record that passes is tuned in a moment
    grid.write_text(
        "b = [0.98]\ngyro_median_len = [1]\ngyro_avg_len = [1]\naccel_median_len = [1]\naccel_avg_len = [1]\n"
    )
    for name in ("export", "push", "tune"):
        argv = _commands(record, tmp)[name] + (["--grid", str(grid)] if name == "tune" else [])
        code, err = _run(argv, capsys)
        if code == 0:  # a record that passes the check exports, and is tuned (which writes into it)
            assert name in ("export", "tune"), (name, err)
            if name == "export":
                assert (tmp / "out.h").exists()
                (tmp / "out.h").unlink()
            record.write_bytes(data)
            continue
        # refused (2) or, for a record that passed, the missing port (3); always one line
        assert code == 2 or (name == "push" and code == 3 and "nonexistent" in err), (name, code, err)
        assert err.count("\n") == 1 and err.startswith("hilstation: error:"), err
        assert record.read_bytes() == data
        assert not (tmp / "out.h").exists()
