"""Every column of the tables the CLI prints carries its unit: calibrate's gyro and accelerometer tables, the
parameters of info and probe, tune's rows (ki included)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from hilstation.protocol import PARAM_SPECS
from tests.conftest import ROOT, hilstation

SAMPLE = ROOT / "sample_logs" / "paper-10min.mcap"
# the units a heading may end with (docs/calibration-record.md's), and the parameter table's (params.toml)
HEADING_UNITS = ("deg/s", "LSB", "deg", "deg/rt(h)", "deg/h", "deg/h/rt(h)", "g", "m/s/rt(h)")
PARAM_UNITS = {spec.unit for spec in PARAM_SPECS}  # params.toml's
# the units a reader knows: a parameter with another is one to look at (dps/C^k: deg/s per degC^k)
READABLE_UNITS = {
    "1",
    "samples",
    "deg/s",
    "g",
    "Hz",
    "1/s^2",
    "degC",
    "dps/C",
    "dps/C^2",
    "dps/C^3",
    "g/C",
    "g/C^2",
    "g/C^3",
}


def _headings(line: str) -> list[str]:
    """A table header's headings (separated by two spaces or more), without the first (the axis column's title)
    and without the interval's "(95%)"."""
    return [h.replace("(95%)", "").strip() for h in re.split(r"\s{2,}", line.strip())[1:]]


def _table_after(lines: list[str], title: str) -> list[str]:
    start = lines.index(title) + 1
    rows = []
    for line in lines[start:]:
        if not line.startswith("    "):
            break
        rows.append(line)
    return rows


def test_every_heading_of_the_calibrate_tables_ends_with_a_unit(tmp_path: Path) -> None:
    proc = hilstation("calibrate", str(SAMPLE), "--out", str(tmp_path / "r.json"))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    for table in ("  gyro ", "  accel "):
        header = next(line for line in lines if line.startswith(table))  # the table's, before any note
        headings = _headings(header)
        assert len(headings) >= 3, header
        assert [h for h in headings if not h.endswith(HEADING_UNITS)] == [], header
    assert "drift raw deg" in proc.stdout and "drift -bias deg" in proc.stdout


def test_every_parameter_info_and_probe_print_carries_its_unit() -> None:
    info = hilstation("info", str(SAMPLE))
    assert info.returncode == 0, info.stderr
    rows = _table_after(info.stdout.splitlines(), "  parameters at start:")
    probe = hilstation("probe", "--port", "sim://?speed=max")
    assert probe.returncode == 0, probe.stderr
    rows_probe = _table_after([f"  {line}" for line in probe.stdout.splitlines()], "  parameters")
    assert len(rows) == len(PARAM_SPECS)
    assert len(rows_probe) == len(PARAM_SPECS)
    for row in rows + rows_probe:
        fields = row.split()
        assert len(fields) == 3 and fields[2] in PARAM_UNITS, row
    assert PARAM_UNITS <= READABLE_UNITS


@pytest.mark.slow
def test_tune_gives_the_bias_integrator_gain_its_unit(tmp_path: Path) -> None:
    proc = hilstation("tune", str(SAMPLE), "--bias-integrator", "--record", str(tmp_path / "r.json"))
    assert proc.returncode == 0, proc.stderr
    gains = re.findall(r" ki [\d.]+\s*(\S*)", proc.stdout)
    assert gains and set(gains) == {"1/s^2"}, gains
    assert "windows 1/1/1/1 samples" in proc.stdout
