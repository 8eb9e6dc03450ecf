"""`hilstation sim` as another program sees it: a real pty (and loopback TCP) opened with pyserial."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import serial

from hilstation.protocol.messages import DeviceInfo, Hello, Status, StatusRequest, StreamStart, StreamStop
from tests.conftest import SimProcess, poll_until
from tests.sim.client import Client, pump_checking_real_time

pytestmark = pytest.mark.slow  # the simulator's process over a real pty, in real and accelerated time


def test_pty_speaks_the_protocol(sim_factory: type[SimProcess], tmp_path: Path) -> None:
    sim = sim_factory("--speed", "max", "--flash", "none", "--stats-json", str(tmp_path / "stats.json"))
    path = sim.next_path()
    assert path.startswith("/dev/pts/")
    c = Client(serial.Serial(path, 115200, timeout=0.05))
    assert isinstance(c.request(Hello(proto_major=1)), DeviceInfo)
    c.request(StreamStart(streams=3))
    samples = c.pump_samples(2000)
    seqs = [s.sample_seq for s in samples]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # max speed over a pty: nothing lost
    c.request(StreamStop(streams=3))  # the reply comes after every sample sent before it
    received = len(c.seen.samples)
    c.close()
    code, err = sim.stop()
    assert code == 0
    # the exit line counts what the host read, faults or not (it once said "0 delivered" here)
    delivered = int(re.search(r"(\d+) delivered", err).group(1))  # type: ignore[union-attr]
    assert delivered == received >= 2000, err
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["link"]["samples_delivered"] == received


def test_pty_realtime_rate(sim_factory: type[SimProcess]) -> None:
    sim = sim_factory("--flash", "none")
    c = Client(serial.Serial(sim.next_path(), 115200, timeout=0.05))
    c.request(Hello(proto_major=1))
    c.request(StreamStart(streams=1))
    pump_checking_real_time(c, 1.0)


def test_pty_disconnect_and_stable_link(sim_factory: type[SimProcess], tmp_path: Path) -> None:
    link = tmp_path / "imu0"
    # the outage 20 s into the board's clock (4 s of wall time at speed 5): the handshake and the stream's start
    # come well before it on a busy machine too (at 4 s, 0.8 s of wall time, a slow HELLO landed in it)
    sim = sim_factory("--speed", "5", "--flash", "none", "--disconnect", "20:3", "--link", str(link))
    first = sim.next_path()
    assert os.path.realpath(link) == first
    c = Client(serial.Serial(str(link), 115200, timeout=0.05))
    c.request(Hello(proto_major=1))
    c.request(StreamStart(streams=3))
    with pytest.raises(serial.SerialException):
        c.pump_for(30.0)  # a bound: the outage ends it at about 4 s
        c.poll()
    before = c.seen.samples[-1].sample_seq
    second = sim.next_path()  # the board is back on a new pty; the link follows it
    assert second != first

    def reopened() -> Client | None:
        try:
            return Client(serial.Serial(str(link), 115200, timeout=0.05))
        except serial.SerialException:
            return None

    c2 = poll_until(reopened, 30, "the board to open again behind the link", interval_s=0.05)
    assert isinstance(c2.request(Hello(proto_major=1)), DeviceInfo)
    after = c2.pump_samples(20)
    assert after[0].sample_seq - before > 250  # 3 s at 100 Hz went by while unplugged


def test_what_a_host_never_read_is_not_counted_delivered(sim_factory: type[SimProcess], tmp_path: Path) -> None:
    # a host that stops reading (busy, or stalled) leaves more in the pty than FIONREAD tells (the line
    # discipline's 4 KiB; the flip buffers hold the rest): the cable pull loses all of it, and the simulator's
    # ground truth must say so, or a capture's exact loss accounting reads as wrong
    stats_path = tmp_path / "stats.json"
    # the outage at 4 s of wall time, after the handshake and 20 samples however busy the machine (as above)
    sim = sim_factory("--speed", "5", "--flash", "none", "--disconnect", "20:1", "--stats-json", str(stats_path))
    first = sim.next_path()
    c = Client(serial.Serial(first, 115200, timeout=0.05))
    c.request(Hello(proto_major=1))
    c.request(StreamStart(streams=3))
    c.pump_samples(20)
    received = len(c.seen.samples)  # from here on the host reads nothing
    assert sim.next_path() != first  # the outage came and went: the board is on a new pty
    c.close()
    code, _ = sim.stop()
    assert code == 0
    link = json.loads(stats_path.read_text())["link"]
    assert link["samples_delivered"] == received, (link["samples_delivered"], received)


def test_tcp_loopback(sim_factory: type[SimProcess]) -> None:
    sim = sim_factory("--speed", "max", "--flash", "none", "--tcp", "127.0.0.1:0")
    url = sim.next_path()
    assert url.startswith("socket://127.0.0.1:")
    c = Client(url)
    assert isinstance(c.request(Hello(proto_major=1)), DeviceInfo)
    assert isinstance(c.request(StatusRequest()), Status)


def test_tcp_refuses_non_loopback() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", "sim", "--tcp", "0.0.0.0:5760"],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert proc.returncode == 2
    assert (
        proc.stderr.strip()
        == "hilstation: error: the simulator listens on loopback only; 0.0.0.0 is not a loopback address"
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--speed", "fast"], "speed must be a number or 'max'"),
        (["--corrupt", "2"], "corrupt is a probability in [0, 1]"),
        (["--disconnect", "soon"], "disconnect must be AT_S:DURATION_S"),
        (["--profile", "nosuch"], "nosuch"),
        (["--orientation", "up"], "up"),
    ],
)
def test_bad_options_are_one_line_errors(args: list[str], message: str) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", "sim", *args, "--for", "1s"],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
