"""Build and run the C firmware core as a device on a pty (firmware_proto/fw/host/hs_fw_host.c).

    build = build_fw_host(tmp_path)                      # make fw-host into tmp_path
    path, proc = start_fw_host(tmp_path, flash=tmp_path / "flash.bin")
    with DeviceSession(path, handshake_timeout_s=HANDSHAKE_S) as s: ...
    stop_fw_host(proc)                                   # SIGTERM; returns the exit status

or, in a test, the `fw_device` fixture (re-export it from a conftest: `from tests.fw.device import
fw_host_binary, fw_device`), which yields the pty path of a fresh device and stops it afterwards.

Sensor input: `write_sensor_file` writes the 14-byte records hs_fw_host reads (7 little-endian int16:
gyro x y z, accel x y z, temperature raw), one per produced sample; `paper_records` makes them with the
Python sensor simulator.
"""

from __future__ import annotations

import itertools
import os
import select
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy.typing as npt
import pytest

from hilstation.protocol import PROTOCOL_MAJOR, PROTOCOL_MINOR, MessageDecoder, Received, encode_message
from hilstation.protocol.messages import DeviceInfo, Hello, Log, Sample, Status
from hilstation.sim.feed import encode_records
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorBlock, SensorSimulator
from hilstation.transport import open_port
from tests.conftest import PROTO, made_once

HANDSHAKE_S = 10.0  # generous: the device boots for 300 ms, and the machine may be loaded
START_S = 30.0  # until hs_fw_host prints its pty
STOP_S = 10.0


def make(build_dir: Path, *targets: str, **variables: str) -> str:
    """Runs make in firmware_proto with BUILD=build_dir; fails the test with make's output on an error."""
    args = ["make", "-s", "-C", str(PROTO), f"BUILD={build_dir}", f"PYTHON={sys.executable}", *targets]
    args += [f"{k}={v}" for k, v in variables.items()]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600, check=False)
    if proc.returncode != 0:
        pytest.fail(f"make {' '.join(targets)} failed:\n{proc.stdout}\n{proc.stderr}")
    return proc.stdout


def build_fw_host(build_dir: Path, defaults_header: Path | None = None) -> Path:
    """Builds hs_fw_host into build_dir (FW_DEFAULTS=defaults_header when given); returns the binary.

    One build_dir per defaults header: make rebuilds when the header changes, but two headers sharing
    a directory would keep rebuilding each other's binary.
    """
    variables = {"FW_DEFAULTS": str(defaults_header)} if defaults_header is not None else {}
    make(build_dir, "fw-host", **variables)
    binary = build_dir / "hs_fw_host"
    assert binary.is_file(), f"make fw-host did not produce {binary}"
    return binary


def write_sensor_file(path: Path, gyro_raw: npt.ArrayLike, accel_raw: npt.ArrayLike, temp_raw: npt.ArrayLike) -> Path:
    """Writes records of 7 little-endian int16 (gyro x y z, accel x y z, temperature) to path."""
    path.write_bytes(encode_records(gyro_raw, accel_raw, temp_raw))
    return path


def paper_records(n: int, seed: int = 1) -> SensorBlock:
    """n raw reads of the 'paper' board at 100 Hz, from the Python sensor simulator."""
    return SensorSimulator(load_profile("paper"), seed=seed).next_block(n)


def start_fw_host(
    build_dir: Path,
    *,
    sensors: Path | bytes | None = None,
    flash: Path | None = None,
    speed: float = 1.0,
    fault_filter: bool = False,
    defaults_header: Path | None = None,
    link: Path | None = None,
    uid: bytes | None = None,
    boot_ms: int | None = None,
    unplug_on: str | None = None,
    wait_ready: bool = True,
) -> tuple[str, subprocess.Popen[bytes]]:
    """Builds (if needed) and starts hs_fw_host; returns (pty path, process) once the pty exists.

    sensors: a record file (rewound at its end), or bytes fed through stdin (the device stops producing
    samples when they end). Returns the --link path when given, else /dev/pts/N. unplug_on: TYPE:N:S, the
    link drops for S s at the N-th request of TYPE (a new pty follows: read_pty_line). wait_ready: return
    only once the device answers a HELLO (see wait_until_ready).
    """
    binary = build_dir / "hs_fw_host"
    if defaults_header is not None or not binary.is_file():
        # not again where it was built: the shared build (fw_host_build) is only read, and two makes in one
        # folder race on its config stamp
        binary = build_fw_host(build_dir, defaults_header)
    args = [str(binary), "--speed", repr(float(speed))]
    if isinstance(sensors, Path):
        args += ["--sensors", str(sensors)]
    elif sensors is not None:
        args += ["--sensors", "-"]
    if flash is not None:
        args += ["--flash", str(flash)]
    if fault_filter:
        args.append("--fault-filter")
    if link is not None:
        args += ["--link", str(link)]
    if uid is not None:
        args += ["--uid", uid.hex()]
    if boot_ms is not None:
        args += ["--boot-ms", str(boot_ms)]
    if unplug_on is not None:
        args += ["--unplug-on", unplug_on]
    proc = subprocess.Popen(
        args,
        stdin=subprocess.PIPE if isinstance(sensors, bytes) else subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    if isinstance(sensors, bytes):
        assert proc.stdin is not None
        proc.stdin.write(sensors)  # a pipe holds 64 KiB; larger inputs belong in a file
        proc.stdin.close()
    try:
        line = _first_line(proc, START_S)
    except BaseException:
        stop_fw_host(proc)
        raise
    if not line.startswith("pty /dev/"):
        stop_fw_host(proc)
        pytest.fail(f"hs_fw_host printed {line!r} instead of 'pty /dev/...'")
    path = line.removeprefix("pty ")
    if wait_ready:
        try:
            wait_until_ready(path, START_S)
        except BaseException:
            stop_fw_host(proc)
            raise
    return (str(link) if link is not None else path), proc


def wait_until_ready(path: str, timeout_s: float) -> DeviceInfo:
    """Sends HELLO every 50 ms until the device (ignoring everything while it boots) answers it.

    A DeviceSession opened afterwards gets its HELLO answered at once instead of waiting out a retry
    period. The device has then seen a HELLO: a test of its before-HELLO behaviour must not call this.
    """
    port = open_port(path, timeout=0.05)
    decoder = MessageDecoder()
    deadline = time.monotonic() + timeout_s
    try:
        port.write(b"\x00")
        seq = 0x7000
        while time.monotonic() < deadline:
            seq += 1
            port.write(encode_message(Hello(proto_major=PROTOCOL_MAJOR, proto_minor=PROTOCOL_MINOR), seq=seq))
            answer_by = time.monotonic() + 0.05
            while time.monotonic() < answer_by:
                for item in decoder.feed(port.read(4096)):
                    if isinstance(item, Received) and item.header.is_reply and item.header.ack_seq == seq:
                        assert isinstance(item.message, DeviceInfo), item.message
                        return item.message
    finally:
        port.close()
    pytest.fail(f"the device on {path} did not answer HELLO within {timeout_s:g} s")


def read_pty_line(proc: subprocess.Popen[bytes], timeout_s: float) -> str:
    """The next 'pty /dev/pts/N' hs_fw_host prints (after an --unplug-on outage); returns the path."""
    line = _first_line(proc, timeout_s)
    assert line.startswith("pty /dev/"), line
    return line.removeprefix("pty ")


def _first_line(proc: subprocess.Popen[bytes], timeout_s: float) -> str:
    assert proc.stdout is not None
    fd = proc.stdout.fileno()
    deadline = time.monotonic() + timeout_s
    data = b""
    while b"\n" not in data:
        left = deadline - time.monotonic()
        if left <= 0:
            pytest.fail(f"hs_fw_host printed no pty line within {timeout_s:g} s")
        ready, _, _ = select.select([fd], [], [], left)
        if ready:
            chunk = os.read(fd, 256)
            if not chunk:
                err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
                pytest.fail(f"hs_fw_host exited ({proc.wait()}) before printing its pty: {err}")
            data += chunk
    return data.split(b"\n", 1)[0].decode()


def stop_fw_host(proc: subprocess.Popen[bytes]) -> int:
    """SIGTERM, then wait; the exit status (0 for a clean stop). Kills it if it does not stop."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=STOP_S)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    for stream in (proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()
    return proc.returncode


def fw_host_build(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The build directory holding hs_fw_host with its compiled-in defaults, built once for the whole run."""
    return made_once(tmp_path_factory, "fw-host-build", build_fw_host)


@pytest.fixture(scope="session")
def fw_host_binary(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The build directory holding a freshly built hs_fw_host (compiled-in defaults)."""
    return fw_host_build(tmp_path_factory)


@pytest.fixture
def fw_device(fw_host_binary: Path, tmp_path: Path) -> Iterator[str]:
    """A fresh device (level board, flash in tmp_path/flash.bin) on a pty; stopped after the test."""
    path, proc = start_fw_host(fw_host_binary, flash=tmp_path / "flash.bin")
    try:
        yield path
    finally:
        status = stop_fw_host(proc)
    assert status == 0, f"hs_fw_host exited with {status}"


def assert_paced_across_a_divider_change(samples: list[Sample]) -> None:
    """Samples streamed across sample_rate_divider 10 -> 5 (param_generation 0 -> 1): no gap and no drop, the
    device time stepping 10 ms, then 5 ms."""
    seqs = [x.sample_seq for x in samples]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    slow = [x.device_time_us for x in samples if x.param_generation == 0]
    fast = [x.device_time_us for x in samples if x.param_generation == 1]
    assert {b - a for a, b in itertools.pairwise(slow)} == {10_000}
    assert {b - a for a, b in itertools.pairwise(fast)} == {5_000}


class StreamLog:
    """Stream frames (SAMPLE, STATUS, LOG) a DeviceSession routes to its sink, kept for a test to wait on.

    Pass it as `on_stream`; `wait(predicate, ...)` blocks on a condition variable until the predicate
    holds for the frames seen so far (no polling, no fixed sleeps).
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self.samples: list[Sample] = []
        self.statuses: list[Status] = []
        self.logs: list[Log] = []

    def __call__(self, item: Received) -> None:
        msg = item.message
        with self._cond:
            if isinstance(msg, Sample):
                self.samples.append(msg)
            elif isinstance(msg, Status):
                self.statuses.append(msg)
            elif isinstance(msg, Log):
                self.logs.append(msg)
            self._cond.notify_all()

    def wait(self, predicate: Callable[[StreamLog], bool], timeout_s: float, what: str) -> None:
        with self._cond:
            if not self._cond.wait_for(lambda: predicate(self), timeout_s):
                pytest.fail(f"timed out after {timeout_s:g} s waiting for {what}")

    def wait_samples(self, n: int, timeout_s: float = 30.0) -> list[Sample]:
        """Waits until n more samples than now have arrived; returns a copy of all samples."""
        with self._cond:
            target = len(self.samples) + n
        self.wait(lambda log: len(log.samples) >= target, timeout_s, f"{n} samples")
        with self._cond:
            return list(self.samples)
