"""`hilstation probe`, the README's first command, run as a user runs it against a simulated board."""

from __future__ import annotations

import json
import re

from tests.conftest import SimProcess, hilstation


def test_probe_sim_url_reports_the_paper_board() -> None:
    proc = hilstation("probe", "--port", "sim://?profile=paper&speed=max&flash=none", "--duration", "2m")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "mbed-LPC1768-sim" in out and "ITG3200 + ADXL345 at 100 Hz" in out
    assert re.search(r"cf_b\s+0\.985 1", out)
    m = re.search(r"stream: (\d+) samples over .* \((\d+\.\d+) Hz\) in .*; (\d+) lost, (\d+) link errors", out)
    assert m, out
    assert int(m.group(1)) >= 12000 and m.group(2) == "100.00" and m.group(3) == "0" and m.group(4) == "0"
    sigma_y = float(re.search(r"gyro sigma deg/s\s+x \S+\s+y (\S+)", out).group(1))  # type: ignore[union-attr]
    assert abs(sigma_y / 0.0473 - 1) < 0.1  # the paper's figure


def test_probe_over_a_real_pty(sim_factory: type[SimProcess]) -> None:
    path = sim_factory("--speed", "max", "--flash", "none").next_path()
    proc = hilstation("probe", "--port", path, "--duration", "30s", "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["device"]["protocol"] == "1.2"
    assert report["stream"]["lost_samples"] == 0 and report["stream"]["link_errors"] == 0
    assert report["stream"]["samples"] >= 3000
    assert {p["name"] for p in report["parameters"]} >= {"cf_b", "gyro_median_len", "sample_rate_divider"}


def test_probe_missing_port_is_one_line_error() -> None:
    proc = hilstation("probe", "--port", "/dev/ttyNOPE0", "--duration", "1s")
    assert proc.returncode == 3
    assert proc.stderr.startswith("hilstation: error: cannot open /dev/ttyNOPE0")
    assert proc.stderr.count("\n") == 1
