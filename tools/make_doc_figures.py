#!/usr/bin/env python3
"""The figures in docs/figures/: every figure `calibrate --plot`, `tune --plot` and `report` draw, of one
simulated paper hour, and pictures of the scope and the capture browser (Qt offscreen). Run from the
repository's folder:

    .venv/bin/python tools/make_doc_figures.py [--capture run.mcap]   (default: captures a paper hour, ~30 s)
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "figures"


def hs(*args: str) -> str:
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen"}
    proc = subprocess.run(
        [sys.executable, "-m", "hilstation", *args], capture_output=True, text=True, env=env, check=False
    )
    if proc.returncode != 0:
        raise SystemExit(f"hilstation {' '.join(args)} failed:\n{proc.stderr}")
    return proc.stderr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--capture", type=Path, help="a one-hour capture (default: capture a simulated paper hour)")
    args = parser.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        capture = args.capture
        if capture is None:
            capture = work / "paper-1h.mcap"
            hs("capture", "--port", "sim://?profile=paper&seed=1&speed=max&flash=none", "--duration", "1h",
               "--out", str(capture), "--quiet")  # fmt: skip
        record = work / "paper.json"
        hs("calibrate", str(capture), "--out", str(record), "--plot", str(OUT))
        hs("tune", str(capture), "--record", str(record), "--plot", str(OUT / "tune-front.png"))
        flash = work / "board.flash"
        hs("push", "--port", f"sim://?speed=max&flash={flash}", str(record), "--save", "--root", str(work))
        report = work / "report.html"
        print(hs("report", str(record), "--capture", str(capture), "-o", str(report)).strip())
        print(hs("scope", "--port", "sim://?profile=paper&seed=1&flash=none", "--duration", "12s",
                 "--picture", str(OUT / "scope.png")).strip())  # fmt: skip
        hs("view", str(ROOT / "sample_logs" / "paper-faults.mcap"), "--select", "70:110", "--duration", "2s",
           "--picture", str(OUT / "view-faults.png"))  # fmt: skip
    for p in sorted(OUT.iterdir()):
        print(f"{p.relative_to(ROOT)}  {p.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
