"""`hilstation export`: golden files for every format, determinism, and the C header compiled into the C core."""

from __future__ import annotations

import json
import subprocess
import tomllib
from collections.abc import Callable
from pathlib import Path

import pytest

from hilstation.device import DeviceSession
from hilstation.device.collect import StreamCollector
from hilstation.device.params import read_values, sample_stream
from hilstation.export.formats import ExportFormat
from hilstation.protocol import PARAMS_BY_NAME, SCHEMA_HASH, to_bits
from hilstation.protocol.messages import SampleFlag
from tests.conftest import PROTO, hilstation
from tests.loop.boards import Board

GOLDEN = Path(__file__).parent / "golden"
RECORD = GOLDEN / "tuned-record.json"
SUFFIX = {ExportFormat.C_HEADER: "h", ExportFormat.JSON: "json", ExportFormat.TOML: "toml"}


@pytest.mark.parametrize("fmt", list(ExportFormat))
def test_export_matches_the_golden_file(fmt: ExportFormat, tmp_path: Path) -> None:
    out = tmp_path / f"out.{SUFFIX[fmt]}"
    proc = hilstation("export", str(RECORD), "--format", fmt.value, "-o", str(out))
    assert proc.returncode == 0, proc.stderr
    golden = GOLDEN / f"tuned.{SUFFIX[fmt]}"
    assert out.read_text() == golden.read_text(), f"regenerate with: hilstation export {RECORD} --format {fmt.value}"
    again = hilstation("export", str(RECORD), "--format", fmt.value)
    assert again.stdout == out.read_text()  # deterministic, and stdout = file


def test_json_and_toml_hold_the_record_values_exactly() -> None:
    given = json.loads(RECORD.read_text())["parameters"]
    j = json.loads((GOLDEN / "tuned.json").read_text())["parameters"]
    t = tomllib.loads((GOLDEN / "tuned.toml").read_text())["parameters"]
    for name, value in given.items():
        spec = PARAMS_BY_NAME[name]
        bits = to_bits(spec.type, value)
        assert int(j[name]["bits"], 16) == bits and j[name]["from_record"]
        assert to_bits(spec.type, j[name]["value"]) == bits
        assert to_bits(spec.type, t[name]) == bits
    assert not j["sample_rate_divider"]["from_record"]  # completed with the default


def test_export_refuses_an_out_of_range_record(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    record = {"format": "hilstation.calibration", "version": 1, "parameters": {"accel_avg_len": 0}}
    bad.write_text(json.dumps(record | {"parameter_schema_hash": f"0x{SCHEMA_HASH:08X}"}))
    proc = hilstation("export", str(bad), "--format", "c-header", "-o", str(tmp_path / "x.h"))
    assert proc.returncode == 2 and "accel_avg_len = 0 is outside [1, 64]" in proc.stderr
    assert not (tmp_path / "x.h").exists()


def test_the_exported_header_is_what_the_c_core_boots_with(tmp_path: Path, make_board: Callable[..., Board]) -> None:
    from tests.fw.device import build_fw_host

    header = tmp_path / "defaults.h"
    assert hilstation("export", str(RECORD), "--format", "c-header", "-o", str(header)).returncode == 0
    board = make_board("fw-host")
    board.fw_host = build_fw_host(tmp_path / "build-exported", defaults_header=header)
    board.flash.unlink(missing_ok=True)  # no flash image: the compiled-in defaults are what it runs
    board.restart()
    with DeviceSession(board.path) as s:
        values = read_values(s)
    params = json.loads(RECORD.read_text())["parameters"]
    for name, value in params.items():
        spec = PARAMS_BY_NAME[name]
        assert values.bits[spec.id] == to_bits(spec.type, value), name


def test_a_header_for_another_schema_does_not_compile(tmp_path: Path) -> None:
    header = tmp_path / "stale.h"
    header.write_text("#define HS_EXPORT_SCHEMA_HASH 0x12345678u\n")
    proc = subprocess.run(
        ["make", "-s", "-C", str(PROTO), f"BUILD={tmp_path / 'b'}", f"FW_DEFAULTS={header}", "fw-host"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode != 0
    assert "made for another parameter schema" in proc.stderr


@pytest.mark.slow
def test_a_firmware_built_from_an_exported_thermal_calibration_compensates_from_its_first_sample(
    tmp_path: Path, make_board: Callable[..., Board]
) -> None:
    from tests.fw.device import build_fw_host

    # the record's compensation calibrated over 0..20 degC: the paper board's feed (about 25 degC) is outside it
    thermal = {
        "thermal_enable": 1,
        "thermal_t_ref_c": 10.0,
        "thermal_t_min_c": 0.0,
        "thermal_t_max_c": 20.0,
        "gyro_tc1_x_dps_per_c": 0.03,
        "gyro_tc3_z_dps_per_c3": -2e-5,
        "accel_tc2_z_g_per_c2": 1e-5,
    }
    record = json.loads(RECORD.read_text())
    record["parameters"] |= thermal
    path = tmp_path / "thermal.json"
    path.write_text(json.dumps(record))
    header = tmp_path / "defaults.h"
    assert hilstation("export", str(path), "--format", "c-header", "-o", str(header)).returncode == 0
    assert "#define HS_DEFAULT_THERMAL_ENABLE_BITS 0x00000001u" in header.read_text()
    toml = tomllib.loads(hilstation("export", str(path), "--format", "toml").stdout)["parameters"]
    assert all(
        to_bits(PARAMS_BY_NAME[n].type, toml[n]) == to_bits(PARAMS_BY_NAME[n].type, v) for n, v in thermal.items()
    )
    board = make_board("fw-host")
    board.fw_host = build_fw_host(tmp_path / "build-thermal", defaults_header=header)
    board.flash.unlink(missing_ok=True)  # no flash image: the compiled-in defaults are what it runs
    board.restart()
    sink = StreamCollector()
    with DeviceSession(board.path, on_stream=sink) as s:
        values = read_values(s)
        with sample_stream(s):
            sink.wait_for_span(s, 0.5)
    samples = sink.samples
    for name, value in thermal.items():
        spec = PARAMS_BY_NAME[name]
        assert values.bits[spec.id] == to_bits(spec.type, value), name
    assert samples and all(x.sample_flags & SampleFlag.THERMAL_CLIPPED for x in samples)
