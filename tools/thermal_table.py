#!/usr/bin/env python3
"""Tune and verify on a warming board with the thermal compensation beside without it (docs/thermal.md; issue
16's warming-board table with a column added).

The simulated itg3200-adxl345 board (seed 1): its chamber run (heat-cool, 55 min) calibrated with --thermal,
and its warming hour (the die warms 4 degC with a 300 s time constant after power-up) captured. Two records of
the warming hour: calibrated from it (a constant bias and offsets), and the chamber's compensation with its
level moved to this hour's bias by the same calibration (calib/thermal_params.py). Each is tuned (the default
objective, calibration/tune-grid.toml), pushed with its winner to a board warming up, and verified; the
thermal check of the warming hour says what each leaves of the bias' swing.

    .venv/bin/python tools/thermal_table.py [--work DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hilstation.bench.thermal_check import ThermalCheckRequest, thermal_check
from hilstation.bench.tune import TuneRequest, crossover_of, tune
from hilstation.tune.search import Candidate

BOARD = "sim://?profile=itg3200-adxl345&seed=1&speed=max"


def hilstation(*args: str, cwd: Path) -> str:
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", *args], cwd=cwd, capture_output=True, text=True, check=False
    )
    if proc.returncode not in (0, 1):  # verify exits 1 when the board differs: a figure, not a failure here
        raise SystemExit(f"hilstation {' '.join(args)}: {proc.stderr.strip()}")
    return proc.stdout


def records(work: Path) -> dict[str, Path]:
    """The two records of the warming hour, by column name."""
    hilstation("capture", "--port", f"{BOARD}&thermal=heat-cool&flash=none", "--duration", "55m", "--out",
               "chamber.mcap", "--quiet", cwd=work)  # fmt: skip
    hilstation("calibrate", "chamber.mcap", "--thermal", "--out", "compensated.json", cwd=work)
    hilstation("capture", "--port", f"{BOARD}&flash=none", "--duration", "1h", "--out", "warming.mcap", "--quiet",
               cwd=work)  # fmt: skip
    hilstation("calibrate", "warming.mcap", "--out", "plain.json", cwd=work)
    hilstation("calibrate", "warming.mcap", "--out", "compensated.json", cwd=work)  # the level, moved to T_ref
    return {"calibrated from the hour": work / "plain.json", "with thermal compensation": work / "compensated.json"}


def verify(work: Path, record: Path, name: str) -> float:
    """The tuned record pushed and saved to a board warming up, then verified: the largest difference (deg)."""
    port = f"{BOARD}&flash={work / (name + '.flash')}"
    hilstation("push", str(record), "--port", port, "--any-board", "--save", cwd=work)
    report = json.loads(hilstation("verify", "--port", port, "--duration", "10m", "--json", cwd=work))
    return float(max(report["max_pitch_err_deg"], report["max_roll_err_deg"]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--work", type=Path, help="keep the captures and records here [a temporary folder]")
    args = parser.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="thermal-table-"))
    work.mkdir(parents=True, exist_ok=True)
    columns: list[tuple[str, Candidate, Candidate, float, str]] = []
    for name, record in records(work).items():
        run = tune(TuneRequest(work / "warming.mcap", record=record, jobs=2))
        check = "-"
        if "compensation" in name:
            ck = thermal_check(ThermalCheckRequest(work / "warming.mcap", record)).check
            check = " / ".join(f"{a.raw_p2p:.3f} -> {a.compensated_p2p:.3f}" for a in ck.gyro)
        columns.append((name, run.paper, run.choice.winner, verify(work, record, name.split()[0]), check))
    ts_s = 0.01
    out = ["| | " + " | ".join(name for name, *_ in columns) + " |", "|---" * (len(columns) + 1) + "|"]

    def row(label: str, fn: object) -> None:
        out.append(f"| {label} | " + " | ".join(str(fn(*c)) for c in columns) + " |")  # type: ignore[operator]

    row(
        "paper configuration: sigma pitch / roll, deg",
        lambda n, p, w, v, k: f"{p.sigma_pitch_deg:.4f} / {p.sigma_roll_deg:.4f}",
    )
    row("paper configuration: tracking error, deg", lambda n, p, w, v, k: f"{p.tracking_deg:.3f}")
    row("winner", lambda n, p, w, v, k: w.label)
    row("winner: sigma pitch / roll, deg", lambda n, p, w, v, k: f"{w.sigma_pitch_deg:.4f} / {w.sigma_roll_deg:.4f}")
    row("winner: tracking error, deg", lambda n, p, w, v, k: f"{w.tracking_deg:.3f}")
    for i, (man, _) in enumerate(columns[0][2].tracking_per_manoeuvre):
        row(f"  {man}, deg", lambda n, p, w, v, k, i=i: f"{w.tracking_by_manoeuvre_deg[i]:.3f}")
    row(
        "winner: delay gyro / accelerometer, ms",
        lambda n, p, w, v, k: f"{1000 * w.gyro_delay_s:.0f} / {1000 * w.accel_delay_s:.0f}",
    )
    row("winner: drift recovery (2 %), s", lambda n, p, w, v, k: f"{w.settling_s:.2f}")
    row("winner: crossover, Hz", lambda n, p, w, v, k: f"{crossover_of(w, ts_s):.3f}")
    row("verify on a warming board, largest difference, deg", lambda n, p, w, v, k: f"{v:.2g}")
    row("gyro bias swing over the hour, raw -> compensated (thermal-check), x / y / z deg/s", lambda n, p, w, v, k: k)
    print("\n".join(out))
    if args.work is None:
        shutil.rmtree(work)
    return 0


if __name__ == "__main__":
    sys.exit(main())
