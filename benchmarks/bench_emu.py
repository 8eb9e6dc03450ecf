#!/usr/bin/env python3
"""How fast the emulated LPC1768 runs the very image a user flashes, against real time (the baseline the issue
asks for: the 100 Hz stream at least at real time), measured in the same run: with the stream off (the board
sampling, no host), and streaming into `hilstation capture`, both at `--speed max`. Medians of several runs;
the ratio (emulated seconds per wall second) is the figure.

    .venv/bin/python benchmarks/bench_emu.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROTO = ROOT / "firmware_proto"
BUILD = PROTO / "build"


def _build() -> tuple[Path, Path]:
    subprocess.run(["make", "-s", "-C", str(PROTO), "lpc1768-bin", "emu-models"], check=True, capture_output=True)
    return BUILD / "hs_fw_lpc1768.bin", BUILD / "libhs_sensor_models.so"


def _emu(image: Path, models: Path, tmp: Path, *args: str) -> list[str]:
    return [sys.executable, "-m", "hilstation", "emu", str(image), "--models", str(models), "--flash", "none",
            "--speed", "max", "--stats-json", str(tmp / "stats.json"), *args]  # fmt: skip


def stream_off(image: Path, models: Path, tmp: Path, seconds: float) -> float:
    """Emulated seconds per wall second, no host: the board boots and samples."""
    start = time.perf_counter()
    subprocess.run(_emu(image, models, tmp, "--for", f"{seconds}s"), check=True, capture_output=True)
    wall = time.perf_counter() - start
    return float(json.loads((tmp / "stats.json").read_text())["emulated_s"]) / wall


def streaming(image: Path, models: Path, tmp: Path, seconds: float) -> float:
    """Device seconds per wall second of a capture of `seconds` from the emulated board."""
    link = tmp / "pty"
    cmd = _emu(image, models, tmp, "--link", str(link))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert proc.stdout is not None
        proc.stdout.readline()  # the line announcing the pty
        out = tmp / f"emu-{time.monotonic_ns()}.mcap"  # a capture never overwrites a file
        start = time.perf_counter()
        capture = [sys.executable, "-m", "hilstation", "capture", "--port", str(link), "--duration", f"{seconds}s"]
        subprocess.run([*capture, "--out", str(out)], check=True, capture_output=True, cwd=tmp)
        wall = time.perf_counter() - start
    finally:
        proc.terminate()
        proc.wait(30)
    return seconds / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="5 s of device time a run instead of 30")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    seconds = 5.0 if args.quick else 30.0
    image, models = _build()
    print(f"the LPC1768 image ({image.stat().st_size:,} B) on the emulator, --speed max, {seconds:.0f} s a run")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for name, run in (("stream off (no host)", stream_off), ("streaming into a capture", streaming)):
            ratio = statistics.median(run(image, models, tmp, seconds) for _ in range(args.repeats))
            print(f"  {name:28s} ratio {ratio:.2f}x real time (baseline: real time, 1.00x)")


if __name__ == "__main__":
    main()
