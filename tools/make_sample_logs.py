"""Make sample_logs/: the recordings a user can try every command on, and that the tests use.

  python tools/make_sample_logs.py --realdata DIR        everything; without --realdata the simulated only
  python tools/make_sample_logs.py --only sim --out DIR  the simulated captures only, into DIR
  python tools/make_sample_logs.py --check               make them again in a temporary folder, compare

Simulated captures are made by `hilstation capture` from the simulated board at max speed, where what the
board sends depends only on its options and the host's requests: making them again gives the same samples,
events, statuses and records (only host times, host names and wall-clock figures differ). The real
recordings are converted by `hilstation import` from the public data sets in --realdata DIR (as published:
mpu6050-stationary/ and xsens-multipos/; tests/sample_logs.py rebuild_sources writes them from sample_logs/
itself, bit for bit); a conversion is the same file byte for byte every time
(SOURCE_DATE_EPOCH fixes its one timestamp). sample_logs/README.md says where each file came from.

Exit status: 0 done (or --check found no difference), 1 --check found differences, 2 bad use.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np

from hilstation.log.capture_events import CaptureEvent, UnknownEvent, event_json
from hilstation.log.reader import Capture, load_capture

SAMPLE_LOGS = ROOT / "sample_logs"
IMPORT_EPOCH = "1797292800"  # 2026-12-15T00:00:00Z, when sample_logs/ was made: `started_utc` of every conversion


@dataclass(frozen=True)
class SimLog:
    """A capture of the simulated board."""

    name: str
    port: str
    duration: str
    label: str
    notes: str


@dataclass(frozen=True)
class RealLog:
    """A public recording converted with `hilstation import` (paths relative to the realdata folder)."""

    name: str
    sources: tuple[str, ...]
    preset: str
    label: str


SIM_LOGS = (
    SimLog(
        "paper-10min.mcap",
        "sim://?profile=paper&seed=1&speed=max&flash=none",
        "10m",
        "paper board, 10 min stationary",
        "the seed paper's ITG-3200 + ADXL345 board (profile paper), flat on the bench, +z up",
    ),
    SimLog(
        "paper-tumble.mcap",
        "sim://?profile=paper&seed=2&speed=max&flash=none&motion=tumble:dwell=12,move=4",
        "192s",
        "paper board, 12-pose tumble",
        "six faces up, then six tilted poses; 12 s still in each, 4 s turns (motion tumble:dwell=12,move=4)",
    ),
    SimLog(
        "paper-faults.mcap",
        "sim://?profile=paper&seed=3&speed=max&flash=none&corrupt=2e-5&disconnect=60:5&reset=120",
        "3m",
        "paper board with faults",
        "bit errors on the link (corrupt 2e-5 per byte: gaps), a 5 s USB unplug at 60 s (an outage), "
        "an MCU reset at 120 s (a device restart)",
    ),
)

MPU = "mpu6050-stationary"
REAL_LOGS = (
    RealLog(
        "mpu6050-10min.mcap", (f"{MPU}/unmoved-with-x-pointing-forward-10min.csv",), "mpu6050", "MPU-6050 10 min, z up"
    ),
    RealLog("mpu6050-z-up.mcap", (f"{MPU}/unmoved-with-x-pointing-forward.csv",), "mpu6050", "MPU-6050 2 min, z up"),
    RealLog(
        "mpu6050-x-up.mcap", (f"{MPU}/unmoved-with-z-pointing-front-and-x-up.csv",), "mpu6050", "MPU-6050 2 min, x up"
    ),
    RealLog(
        "mpu6050-y-down.mcap",
        (f"{MPU}/unmoved-with-z-pointing-front-and-y-down.csv",),
        "mpu6050",
        "MPU-6050 2 min, y down",
    ),
    RealLog(
        "mpu6050-rotate-x-forward.mcap",
        (f"{MPU}/rotations/rotate-ccw-around-x-pointing-forward.csv",),
        "mpu6050",
        "MPU-6050 two ccw turns about x (x forward)",
    ),
    RealLog(
        "mpu6050-rotate-x-up.mcap",
        (f"{MPU}/rotations/rotate-ccw-around-x-pointing-up.csv",),
        "mpu6050",
        "MPU-6050 two ccw turns about x (x up)",
    ),
    RealLog(
        "mpu6050-rotate-y-left.mcap",
        (f"{MPU}/rotations/rotate-ccw-around-y-pointing-left.csv",),
        "mpu6050",
        "MPU-6050 two ccw turns about y (y left)",
    ),
    RealLog(
        "mpu6050-rotate-z-up.mcap",
        (f"{MPU}/rotations/rotate-ccw-around-z-pointing-up.csv",),
        "mpu6050",
        "MPU-6050 two ccw turns about z (z up)",
    ),
    RealLog(
        "xsens-multipos.mcap",
        ("xsens-multipos/xsens_acc.txt", "xsens-multipos/xsens_gyro.txt"),
        "xsens-imutk",
        "Xsens multi-position sequence (IMU-TK test data)",
    ),
)


def hilstation(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None) -> None:
    """The real command line, as a user runs it; stops the script with its message if it fails."""
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", *args],
        cwd=cwd,
        env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        raise SystemExit(f"make_sample_logs: hilstation {' '.join(args)} failed: {proc.stderr.strip()}")


def make_sim(log: SimLog, out: Path) -> Path:
    path = out / log.name
    hilstation(
        "capture",
        "--port",
        log.port,
        "--duration",
        log.duration,
        "--out",
        str(path),
        "--label",
        log.label,
        "--notes",
        log.notes,
        "--force",
        "--quiet",
    )
    return path


def make_real(log: RealLog, out: Path, realdata: Path) -> Path:
    path = (out / log.name).resolve()
    hilstation(
        "import",
        *log.sources,
        "--preset",
        log.preset,
        "--label",
        log.label,
        "--out",
        str(path),
        "--force",
        cwd=realdata,  # the source paths recorded in the file are relative to the data set, as listed above
        env={"SOURCE_DATE_EPOCH": IMPORT_EPOCH},
    )
    return path


# -- comparing two captures of the simulated board --------------------------------------------------

# What a capture takes from the host's clock and machine, which cannot repeat: host times and durations, the
# command line (it names the output path), and the board's count of frames received from the host (it includes
# the HELLO a reconnecting host sends while the board's stream runs on, whose place in that stream is a race
# between the host's reader and its writer; the samples themselves do not depend on it).
_HOST_KEYS = {"host_time_ns", "outage_s", "started_utc", "wall_s", "start_ns", "end_ns", "command", "rx_frames_ok"}


def _without_host(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _without_host(v) for k, v in value.items() if k not in _HOST_KEYS}
    if isinstance(value, Sequence) and not isinstance(value, (str, bytes)):  # lists, and a capture's statuses
        return [_without_host(v) for v in value]
    return value


def _stored(event: CaptureEvent) -> dict[str, Any]:
    """An event as its file stores it, less the host clock (which differs on every run)."""
    if isinstance(event, UnknownEvent):
        return {"kind": event.kind, **event.fields}
    return event_json(event)


def differences(made: Capture, kept: Capture) -> list[str]:
    """What differs between two captures, host clocks and the host's own record aside."""
    found = []
    if made.samples.shape != kept.samples.shape or made.samples.tobytes() != kept.samples.tobytes():
        rows = min(made.samples.size, kept.samples.size)
        bad = np.flatnonzero(made.samples[:rows] != kept.samples[:rows])
        first = f"first at row {bad[0]}" if bad.size else "lengths differ"
        found.append(f"samples: {made.samples.size} vs {kept.samples.size} rows, {first}")
    made_events, kept_events = [_stored(e) for e in made.events], [_stored(e) for e in kept.events]
    for what, made_items, kept_items in (
        ("events", made_events, kept_events),
        ("statuses", made.statuses, kept.statuses),
        ("logs", made.logs, kept.logs),
    ):
        a, b = _without_host(made_items), _without_host(kept_items)
        if a != b:
            pairs = [(x, y) for x, y in zip(a, b, strict=False) if x != y]
            first = f"first {pairs[0][0]} vs {pairs[0][1]}" if pairs else "only in their number"
            found.append(f"{what}: {len(a)} vs {len(b)}, {first}")
    names = set(made.metadata) | set(kept.metadata)
    for name in sorted(names - {"hilstation.host"}):
        a, b = _without_host(made.meta(name)), _without_host(kept.meta(name))
        if a != b:
            keys = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            found.append(f"metadata {name}: {', '.join(keys)} differ")
    if made.channels != kept.channels:
        found.append(f"channels: {made.channels} vs {kept.channels}")
    return found


def check(out: Path, only: str, realdata: Path | None) -> int:
    """Make the logs again in out and compare them with sample_logs/; returns the exit status."""
    problems = []
    if only in ("sim", "all"):
        for log in SIM_LOGS:
            found = differences(load_capture(make_sim(log, out)), load_capture(SAMPLE_LOGS / log.name))
            problems += [f"{log.name}: {d}" for d in found]
            print(f"{log.name}: {'same samples, events and records' if not found else 'DIFFERS'}")
    if only in ("real", "all") and realdata is not None:
        for real in REAL_LOGS:
            same = make_real(real, out, realdata).read_bytes() == (SAMPLE_LOGS / real.name).read_bytes()
            problems += [] if same else [f"{real.name}: the conversion is not byte for byte the same"]
            print(f"{real.name}: {'the same bytes' if same else 'DIFFERS'}")
    for line in problems:
        print(f"  {line}", file=sys.stderr)
    if problems:
        print(
            "make_sample_logs: sample_logs/ is not what this tree makes. If hilstation's capture, import or simulator "
            "changed on purpose, or an upgrade of numpy, scipy, mcap or zstandard changed the simulator's random "
            "streams or the compressed bytes, make them again (the real recordings from their sources: "
            "tests/sample_logs.py rebuild_sources writes those) and say so in the commit.",
            file=sys.stderr,
        )
    return 1 if problems else 0


def describe(path: Path) -> str:
    c = load_capture(path)
    return f"{path.name:<32} {path.stat().st_size / 1e6:6.2f} MB  {c.samples.size:7d} samples  {c.device_span_s:7.1f} s"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=SAMPLE_LOGS, help="where to write [sample_logs/]")
    parser.add_argument("--only", choices=("sim", "real", "all"), default="all", help="which logs [all]")
    parser.add_argument("--realdata", type=Path, help="the public data sets (mpu6050-stationary/, xsens-multipos/)")
    parser.add_argument("--check", action="store_true", help="make them in a temporary folder and compare")
    args = parser.parse_args()
    realdata: Path | None = None if args.realdata is None else args.realdata.resolve()
    if realdata is not None and not (realdata / MPU).is_dir():
        parser.error(f"{realdata} does not hold the public data sets ({MPU}/, xsens-multipos/)")
    if realdata is None:
        if args.only == "real":
            parser.error("--only real needs --realdata DIR")
        print("make_sample_logs: no --realdata: the real recordings are left as they are", file=sys.stderr)
    if args.check:
        with tempfile.TemporaryDirectory(prefix="sample-logs-") as tmp:
            return check(Path(tmp), args.only, realdata)
    args.out.mkdir(parents=True, exist_ok=True)
    made = []
    if args.only in ("sim", "all"):
        made += [make_sim(log, args.out) for log in SIM_LOGS]
    if args.only in ("real", "all") and realdata is not None:
        made += [make_real(log, args.out, realdata) for log in REAL_LOGS]
        licences = args.out / "LICENSES"
        licences.mkdir(exist_ok=True)
        shutil.copyfile(realdata / MPU / "LICENSE.md", licences / "EUPL-1.2.md")
    for path in made:
        print(describe(path))
    return 0


if __name__ == "__main__":
    sys.exit(main())
