#!/usr/bin/env python3
"""The capture path: the sample rate it sustains through a pty, and its CPU use at the paper's 100 Hz.

Runs the real `hilstation capture` on a pty (medians of --repeats):
1. against the replay board (benchmarks/replay_board.py: the simulated board's protocol, a prepared
   sample stream sent as fast as the pty takes it), an hour of device time: samples per second of wall
   time through the whole path (pty read, decode, loss accounting, MCAP write, a flush every second),
   and the capture's CPU time a sample after start-up (the difference from a 10 s capture); and the rate
   while it streams, from the file's receive times of its first and last sample (the difference of two
   captures' wall times moves with anything that shifts the start-up's cost, by 20% between runs here);
2. the same against `hilstation sim --speed max`, whose sensor and filter simulation sets the pace on
   this 2-core machine;
3. in real time at 100 Hz against `hilstation sim`: the capture's CPU time over its wall time from its
   first chunk of samples in the file to 2 s before its end (one running process read twice: a difference
   of two captures came out below zero on a busy machine, where the start-up's own CPU varies by more than
   10 s at 100 Hz costs).

    .venv/bin/python benchmarks/bench_capture.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

from hilstation.log.reader import load_capture

HILSTATION = [sys.executable, "-m", "hilstation"]


@contextlib.contextmanager
def board(tmp: Path, *args: str, replay_samples: int = 0) -> Iterator[Path]:
    """`hilstation sim` (or the replay board with replay_samples) on a pty, up; its link. Stopped however the
    block ends: a failed capture or a closed stdout must not leave a board at full speed behind."""
    sim, link = start_sim(tmp, *args, replay_samples=replay_samples)
    try:
        yield link
    finally:
        stop(sim)


def start_sim(tmp: Path, *args: str, replay_samples: int = 0) -> tuple[subprocess.Popen[str], Path]:
    """`hilstation sim` (or the replay board with replay_samples) on a pty; returns once it is up."""
    link = tmp / "imu0"
    board = (
        [sys.executable, str(Path(__file__).with_name("replay_board.py")), "--samples", str(replay_samples)]
        if replay_samples
        else [*HILSTATION, "sim", "--flash", "none", *args]
    )
    sim = subprocess.Popen(
        [*board, "--link", str(link)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert sim.stdout is not None
    sim.stdout.readline()
    return sim, link


def stop(sim: subprocess.Popen[str]) -> float:
    """Stop the simulator; its CPU time in seconds."""
    sim.send_signal(signal.SIGTERM)
    _, status, usage = os.wait4(sim.pid, 0)
    sim.returncode = os.waitstatus_to_exitcode(status)
    return usage.ru_utime + usage.ru_stime


def start_capture(link: Path, out: Path, duration: str) -> subprocess.Popen[str]:
    """`hilstation capture` of `duration` from link into out (replacing it), quiet; stdout and stderr piped."""
    return subprocess.Popen(
        [*HILSTATION, "capture", "--port", str(link), "--duration", duration, "--out", str(out), "--quiet", "--force"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def run_capture(link: Path, out: Path, duration: str) -> tuple[float, float, str]:
    """(wall s, CPU s of the capture process, its stdout)."""
    start = time.perf_counter()
    proc = start_capture(link, out, duration)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    stdout = proc.stdout.read() if proc.stdout else ""
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"capture failed: {proc.stderr.read() if proc.stderr else ''}")
    return wall, usage.ru_utime + usage.ru_stime, stdout


def cpu_so_far_s(pid: int) -> float:
    """User + system CPU time of a running process, every thread, from /proc/PID/stat (clock ticks)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def steady_capture_cpu(link: Path, out: Path, duration_s: float) -> float:
    """A capture's CPU over its wall time (share of one core) while it streams: from the moment its file first
    grows past its header and metadata (the first chunk of samples, a second in: start-up, imports and the
    handshake are behind it) to 2 s before its end (closing the file, its index and summary, is not the steady
    cost), both read from the running process."""
    out.unlink(missing_ok=True)
    proc = start_capture(link, out, f"{duration_s}s")
    started = time.perf_counter()
    opened = 0  # the file's size once its header and metadata are in (it is created empty)
    while proc.poll() is None:
        size = out.stat().st_size if out.exists() else 0
        if 0 < opened < size:
            break
        opened = opened or size
        time.sleep(0.02)
    else:
        raise SystemExit(f"capture ended before its first chunk of samples: {proc.communicate()[1]}")
    wall0, cpu0 = time.perf_counter(), cpu_so_far_s(proc.pid)
    time.sleep(max(0.0, started + duration_s - 2.0 - wall0))
    # read before poll() reaps it: an ended process's /proc entry stays until then, so this never fails
    wall1, cpu1 = time.perf_counter(), cpu_so_far_s(proc.pid)
    if proc.poll() is not None or wall1 - wall0 < duration_s / 2:
        raise SystemExit(f"capture ended before its window was measured: {proc.communicate()[1]}")
    if proc.wait() != 0:
        raise SystemExit(f"capture failed: {proc.communicate()[1]}")
    return (cpu1 - cpu0) / (wall1 - wall0)


def samples_in(out: str) -> int:
    return int(re.search(r"(\d+) samples", out).group(1))  # type: ignore[union-attr]


def fast_source(tmp: Path, label: str, repeats: int, duration: str, **source: int) -> list[float]:
    """Captures of `duration` against one board: prints the medians; returns [samples/s]."""
    rates, per_sample, cpus, streaming = [], [], [], []
    for _ in range(repeats):
        with board(tmp, "--speed", "max", **source) as link:
            wall0, cpu0, out0 = run_capture(link, tmp / "short.mcap", "10s")  # start-up and handshake
            wall, cpu, out = run_capture(link, tmp / "max.mcap", duration)
        samples, more = samples_in(out), samples_in(out) - samples_in(out0)
        streaming.append(streaming_rate(tmp / "max.mcap"))
        rates.append(more / (wall - wall0))
        per_sample.append((cpu - cpu0) / more * 1e6)
        cpus.append((cpu - cpu0) / (wall - wall0))
    rate, us = statistics.median(rates), statistics.median(per_sample)
    print(
        f"sustained ({label}): {samples} samples, after start-up {rate:,.0f} samples/s = {rate / 100:.0f}x the "
        f"paper's 100 Hz (required: 100,000 samples/s), capture CPU {100 * statistics.median(cpus):.0f}% of one "
        f"core, {us:.1f} us a sample = {1e6 / us:,.0f} samples per second of one core; while streaming "
        f"{statistics.median(streaming):,.0f} samples/s (receive times, first sample to last)"
    )
    return rates


def streaming_rate(path: Path) -> float:
    """Samples per second of wall time between the first and the last sample the capture received."""
    received_ns = load_capture(path).host_time_ns
    return (len(received_ns) - 1) / ((int(received_ns[-1]) - int(received_ns[0])) / 1e9)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 min of device time, 12 s real time")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    duration, samples = ("10m", 60_000) if args.quick else ("1h", 360_000)
    print(f"medians of {args.repeats}")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        fast_source(tmp, "replay board", args.repeats, duration, replay_samples=samples + 5_000)
        fast_source(tmp, "hilstation sim --speed max", args.repeats, duration)
        long_s = 12 if args.quick else 33
        steady = []
        for _ in range(args.repeats if not args.quick else 1):
            with board(tmp) as link:
                steady.append(steady_capture_cpu(link, tmp / "rt.mcap", long_s))
        print(
            f"at 100 Hz in real time: capture CPU after start-up {100 * statistics.median(steady):.1f}% of one core "
            f"(required: at most 2%; a {long_s} s capture, from its first chunk of samples to 2 s before its end)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
