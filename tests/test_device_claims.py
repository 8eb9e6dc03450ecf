"""A board that says what it cannot mean (issue 31, 5-9): probe and capture refuse it in one line naming the
field and its value, exit non-zero, print no traceback, and a capture keeps everything recorded before.

The boards are the simulator with its lies for testing hosts (info.FIELD=VALUE, seq_jump=AT_S:N,
docs/simulator.md); the class of claims is tested in tests/protocol/test_plausible.py.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hilstation.log.capture_events import DeviceFault
from hilstation.log.reader import load_capture
from tests.conftest import SimProcess, hilstation

pytestmark = pytest.mark.slow  # a CLI process against each lying board


SIM = "sim://?speed=max&flash=none"

# (lie, what the refusal must say): DEVICE_INFO claims refused at the handshake
CLAIMS = [
    ("info.sample_period_us=0", "sample_period_us = 0:"),
    ("info.sample_period_us=1", "sample_period_us = 1:"),
    ("info.sample_period_us=0xFFFFFFFF", "sample_period_us = 4294967295:"),
    ("info.sample_period_us=10001", "sample_period_us = 10001:"),
    ("info.param_count=40", "param_count = 40:"),
    ("info.param_count=0", "param_count = 0:"),
    ("info.gyro_lsb_per_dps=nan", "gyro_lsb_per_dps = nan:"),
    ("info.gyro_lsb_per_dps=0", "gyro_lsb_per_dps = 0:"),
    ("info.accel_lsb_per_g=inf", "accel_lsb_per_g = inf:"),
    ("info.accel_lsb_per_g=-256", "accel_lsb_per_g = -256:"),
    ("info.temp_lsb_per_degc=0", "temp_lsb_per_degc = 0:"),
    ("info.temp_offset_degc=nan", "temp_offset_degc = nan:"),
]
# streams that contradict the claim or the device's own clock: caught once the samples show it
STREAMS = [
    ("info.sample_period_us=20000", "sample_period_us = 20000 but its samples are 10000 us apart"),
    ("info.sample_period_us=1000", "sample_period_us = 1000 but its samples are 10000 us apart"),
    ("seq_jump=2:2147483648", "sample_seq went from 199 to 2147483848 (2,147,483,648 samples missing)"),
    ("seq_jump=2:5", "sample_seq went from 199 to 205 (5 samples missing)"),
]


def _one_line(stderr: str, says: str) -> None:
    assert "Traceback" not in stderr and "Warning" not in stderr, stderr
    assert stderr.count("\n") == 1 and stderr.startswith("hilstation: error: "), stderr
    assert says in stderr, stderr


@pytest.mark.parametrize(("lie", "says"), CLAIMS + STREAMS)
def test_probe_refuses_a_lying_board_in_one_line(lie: str, says: str) -> None:
    proc = hilstation("probe", "--port", f"{SIM}&{lie}", "--duration", "4s", timeout=120)
    assert proc.returncode == 4, proc.stderr
    _one_line(proc.stderr, says)
    assert "nan" not in proc.stdout.lower()  # no statistics made from what the board said


@pytest.mark.parametrize(("lie", "says"), CLAIMS)
def test_capture_refuses_a_lying_handshake_before_writing_anything(tmp_path: Path, lie: str, says: str) -> None:
    out = tmp_path / "run.mcap"
    proc = hilstation("capture", "--port", f"{SIM}&{lie}", "--duration", "4s", "--out", str(out), "--quiet")
    assert proc.returncode == 4, proc.stderr
    _one_line(proc.stderr, says)
    assert not out.exists()


@pytest.mark.parametrize(("lie", "says"), STREAMS)
def test_capture_ends_at_a_stream_fault_keeping_what_came_before(tmp_path: Path, lie: str, says: str) -> None:
    out = tmp_path / "run.mcap"
    proc = hilstation("capture", "--port", f"{SIM}&{lie}", "--duration", "4s", "--out", str(out), "--quiet")
    assert proc.returncode == 4, proc.stderr
    _one_line(proc.stderr, says)
    assert f"({out} holds the run up to it)" in proc.stderr
    assert proc.stdout.rstrip().endswith("; device fault"), proc.stdout
    c = load_capture(out)
    summary = c.meta("hilstation.summary")
    assert summary["reason"] == "device fault" and says in summary["fault"]
    assert summary["lost"] == 0  # no fiction counted as loss
    seqs = c.samples["sample_seq"].tolist()
    assert len(seqs) >= 20 and seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # the honest run before it
    faults = [e for e in c.events if isinstance(e, DeviceFault)]
    assert len(faults) == 1 and says in faults[0].message, c.events
    info = hilstation("info", str(out))
    assert info.returncode == 0 and "ended: device fault" in info.stdout, info.stderr
    assert f"    {summary['fault']}\n" in info.stdout  # info says what the fault was, under the reason


def test_an_honest_board_still_probes_and_captures(tmp_path: Path) -> None:
    proc = hilstation("probe", "--port", SIM, "--duration", "4s", "--json", timeout=120)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["device"]["sample_rate_hz"] == 100 and report["stream"]["lost_samples"] == 0
    out = tmp_path / "run.mcap"
    proc = hilstation("capture", "--port", SIM, "--duration", "4s", "--out", str(out), "--quiet")
    assert proc.returncode == 0 and proc.stdout.rstrip().endswith("; complete"), proc.stderr


def test_a_jump_over_an_outage_is_a_fault_and_an_honest_outage_a_loss(tmp_path: Path) -> None:
    # the recorder's stream check spans its reconnects: the samples missed in an outage are what its device
    # time holds (100 at 100 Hz for 1 s), never the 1,000 more the counter jumped meanwhile
    out = tmp_path / "jump.mcap"
    lie = f"{SIM}&disconnect=2:1&seq_jump=2.5:1000"
    proc = hilstation("capture", "--port", lie, "--duration", "5s", "--out", str(out), "--quiet")
    assert proc.returncode == 4, proc.stderr
    _one_line(proc.stderr, "(1,101 samples missing) in 1,020,000 us of device time")
    summary = load_capture(out).meta("hilstation.summary")
    assert summary["reason"] == "device fault" and summary["lost"] == 0 and len(summary["outages"]) == 1
    honest = tmp_path / "honest.mcap"
    proc = hilstation("capture", "--port", f"{SIM}&disconnect=2:1", "--duration", "5s", "--out", str(honest), "--quiet")
    assert proc.returncode == 0 and proc.stdout.rstrip().endswith("; complete"), proc.stderr
    assert load_capture(honest).meta("hilstation.summary")["lost"] == 101


@pytest.mark.parametrize(("lie", "says"), CLAIMS[::3])
def test_conform_fails_the_handshake_rule_with_the_same_line(lie: str, says: str) -> None:
    # conform speaks to the board frame by frame (no session), and applies the same check as a rule
    proc = hilstation("protocol", "conform", "--port", f"{SIM}&{lie}", "--only", "handshake", timeout=120)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    line = next(line for line in proc.stdout.splitlines() if line.strip().startswith("handshake"))
    assert "FAIL" in line and says in line, proc.stdout


def test_hilstation_sim_lies_on_a_pty_too(sim_factory: type[SimProcess], tmp_path: Path) -> None:
    # the same lies as `hilstation sim` flags, for hosts that are not hilstation (a terminal, another program)
    path = sim_factory("--speed", "max", "--flash", "none", "--seq-jump", "1:1000").next_path()
    proc = hilstation("probe", "--port", path, "--duration", "3s", timeout=120)
    assert proc.returncode == 4, proc.stderr
    _one_line(proc.stderr, "(1,000 samples missing)")
    lies = ("--info", "board_name=liar", "--info", "accel_lsb_per_g=0")
    path = sim_factory("--speed", "max", "--flash", "none", *lies).next_path()
    proc = hilstation("capture", "--port", path, "--duration", "1s", "--out", str(tmp_path / "x.mcap"), timeout=120)
    assert proc.returncode == 4, proc.stderr
    _one_line(proc.stderr, "accel_lsb_per_g = 0:")


@pytest.mark.parametrize(
    "bad",
    [
        "info.no_such_field=1",
        "info.sample_period_us=-1",
        "info.param_count=70000",
        "info.gyro_lsb_per_dps=x",
        "seq_jump=5",
    ],
)
def test_a_lie_the_simulator_cannot_tell_is_a_usage_error(bad: str) -> None:
    proc = hilstation("probe", "--port", f"{SIM}&{bad}", timeout=60)
    assert proc.returncode == 3 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert bad.split("=", maxsplit=1)[0] in proc.stderr
