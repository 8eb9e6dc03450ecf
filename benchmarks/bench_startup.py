#!/usr/bin/env python3
"""Start-up: `hilstation --version`, `--help` and `info` on a one-hour capture, against `python -c pass`.

Every command is a fresh process, as a user starts it (the `hilstation` script of the same environment);
the baseline is the bare interpreter measured in the same run, and the figures are medians, because this
machine is shared and noisy. The targets (issue 10): --version within 0.3 s, info on an hour within 0.6 s.

    .venv/bin/python benchmarks/bench_startup.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_load import make_file
from benchmarks.timing import median

TARGETS_S = {"--version": 0.3, "info": 0.6}


def hilstation_command() -> list[str]:
    """The console script beside this interpreter (what a user types), else `python -m hilstation`."""
    script = Path(sys.executable).with_name("hilstation")
    return [str(script)] if script.exists() else [sys.executable, "-m", "hilstation"]


def run_quietly(command: list[str]) -> None:
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a six-minute capture for info instead of an hour")
    parser.add_argument("--repeats", type=int, default=9)
    args = parser.parse_args()
    n = 36_000 if args.quick else 360_000
    hs = hilstation_command()
    with tempfile.TemporaryDirectory() as tmp:
        capture = Path(tmp) / "hour.mcap"
        make_file(capture, n)
        cases = {
            "python -c pass": [sys.executable, "-c", "pass"],
            "--version": [*hs, "--version"],
            "--help": [*hs, "--help"],
            "info": [*hs, "info", str(capture)],
        }
        for command in cases.values():  # once each first: the page cache holds every file afterwards
            run_quietly(command)
        wall = {name: median(lambda c=command: run_quietly(c), args.repeats) for name, command in cases.items()}
    base = wall["python -c pass"]
    print(f"start-up, medians of {args.repeats} fresh processes; info on {n} samples ({n / 360_000:.2f} h at 100 Hz)")
    for name, seconds in wall.items():
        label = "hilstation " + name if name != "python -c pass" else name
        target = TARGETS_S.get(name)
        line = f"{label:<26} {seconds:7.3f} s   ratio {seconds / base:5.1f}x python -c pass"
        if target is not None:
            line += f"   target {target:.1f} s: {'met' if seconds <= target else 'MISSED'}"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
