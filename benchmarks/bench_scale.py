#!/usr/bin/env python3
"""Time and peak memory of `hilstation info` and `hilstation calibrate` on an hour and on a day of capture,
and of a capture through a day-long outage of the simulated board at speed=max.

Each command runs as its own process (the figures include start-up, as a user sees them); peak memory is
the process's maximum resident set (getrusage). The ratios that matter are measured in the same run: the
day against the hour (linear time is a time ratio equal to the duration ratio, 24), and the peak against
the file's size. Medians of several runs; this machine is shared and noisy. The captures are made once
(benchmarks/long_capture.py) and kept in benchmarks/.cache.

    .venv/bin/python benchmarks/bench_scale.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def capture(hours: float) -> Path:
    """The cached capture of `hours` hours, made by another process: a forked child's peak memory counts
    the parent's pages until it execs, so this process stays small (no numpy in it)."""
    code = "import sys; from benchmarks.long_capture import cached; print(cached(float(sys.argv[1])))"
    out = subprocess.run([sys.executable, "-c", code, str(hours)], cwd=ROOT, capture_output=True, text=True, check=True)
    return Path(out.stdout.strip())


def run_once(args: list[str]) -> tuple[float, float]:
    """(wall s, peak resident MB) of one `python -m hilstation ARGS` process."""
    start = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "hilstation", *args], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    assert proc.stderr is not None
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"hilstation {' '.join(args)} failed: {err.decode(errors='replace').strip()}")
    return wall, usage.ru_maxrss / 1024  # ru_maxrss is in KiB on Linux


def measure(args: list[str], repeats: int) -> tuple[float, float]:
    """Median wall s and largest peak MB over repeats runs."""
    runs = [run_once(args) for _ in range(repeats)]
    return statistics.median(w for w, _ in runs), max(m for _, m in runs)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="3 minutes against half an hour (for CI)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    short_h, long_h = (0.05, 0.5) if args.quick else (1.0, 24.0)
    files = {h: capture(h) for h in (short_h, long_h)}
    print(
        f"captures: {short_h:g} h ({files[short_h].stat().st_size / 1e6:.1f} MB) and {long_h:g} h "
        f"({files[long_h].stat().st_size / 1e6:.1f} MB) at 100 Hz; medians of {args.repeats} runs"
    )
    with tempfile.TemporaryDirectory() as tmp:
        commands = {
            "info": lambda f: ["info", str(f)],
            "calibrate": lambda f: ["calibrate", str(f), "--out", str(Path(tmp) / "record.json")],
        }
        for name, argv in commands.items():
            figures = {h: measure(argv(f), args.repeats) for h, f in files.items()}
            for h, (wall, peak) in figures.items():
                size_mb = files[h].stat().st_size / 1e6
                print(
                    f"hilstation {name:<10} {h:>5g} h   {wall:7.2f} s   peak {peak:7.0f} MB   "
                    f"= {peak / size_mb:5.2f}x the file"
                )
            (w1, m1), (w2, m2) = figures[short_h], figures[long_h]
            print(
                f"hilstation {name:<10} {long_h:g} h / {short_h:g} h: time ratio {w2 / w1:.1f}x for "
                f"{long_h / short_h:g}x the samples, peak ratio {m2 / m1:.1f}x"
            )
        outage_s = 3600 if args.quick else 86_400
        port = f"sim://bench?profile=paper&seed=5&speed=max&flash=none&disconnect=60:{outage_s}"
        argv = ["capture", "--port", port, "--duration", f"{outage_s + 120}s", "--reconnect-timeout", "100h"]
        wall, peak = measure([*argv, "--out", str(Path(tmp) / "outage.mcap"), "--force"], args.repeats)
        print(
            f"hilstation capture of a simulated board at speed=max with a {outage_s / 3600:g} h outage: "
            f"{wall:.1f} s wall, peak {peak:.0f} MB = {outage_s / wall:,.0f} s of outage per second"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
