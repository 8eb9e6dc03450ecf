"""The README's tour, run as written: every command in its `sh` block, in a fresh folder."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT, SUMMARY

README = ROOT / "README.md"


def tour_lines() -> list[str]:
    text = README.read_text()
    section = text[text.index("## A five-minute tour") :]
    block = re.search(r"```sh\n(.*?)```", section, re.S)
    assert block, "the tour has no sh block"
    return [line for line in block.group(1).splitlines() if line.strip()]


def test_the_readme_starts_with_its_two_commands() -> None:
    blocks = re.findall(r"```\n(.*?)```", README.read_text(), re.S)
    assert blocks[0].strip().startswith("python3 -m venv .venv && .venv/bin/pip install -e . && ")
    assert blocks[1].strip() == "./tools/test.sh"
    assert "./tools/test.sh" in (ROOT / ".ci" / "run").read_text()


@pytest.mark.slow
def test_the_tour_runs_as_written(tmp_path: Path) -> None:
    """As the README says: from a folder holding sample_logs/ and the .venv its first command made."""
    (tmp_path / "sample_logs").symlink_to(ROOT / "sample_logs")
    script = Path(sys.executable).with_name("hilstation")
    bin_dir = tmp_path / ".venv" / "bin"
    bin_dir.mkdir(parents=True)
    if script.exists():
        (bin_dir / "hilstation").symlink_to(script)
    else:  # an environment without the console script: the same entry point
        (bin_dir / "hilstation").write_text(f'#!/bin/sh\nexec "{sys.executable}" -m hilstation "$@"\n')
        (bin_dir / "hilstation").chmod(0o755)
    lines = tour_lines()
    assert len(lines) == 7 and all(line.startswith((".venv/bin/hilstation ", "mkdir ")) for line in lines)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = []
    for line in lines:
        proc = subprocess.run(
            ["bash", "-c", line], cwd=tmp_path, capture_output=True, text=True, timeout=600, check=False, env=env
        )
        assert proc.returncode == 0, f"{line}\n{proc.stdout}{proc.stderr}"
        out.append(proc.stdout)
    tour = tmp_path / "tour"
    assert "60000 samples at 100.000 Hz" in out[1] and "lost 0 samples" in out[1]
    assert re.search(r"\n    y   \+0\.00\d+ \+- 0\.\d+\s+\+\S+\s+0\.047\d\d", out[2])  # gyro noise, near the paper's
    figures = ("allan-gyro", "allan-accel", "fig4-rate", "fig5-drift", "fig6-angles")
    assert {p.name for p in (tour / "figures").iterdir()} == {f"{n}.{e}" for n in figures for e in ("png", "svg")}
    assert (tour / "front.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "saved to flash slot A" in out[4] and "read back bit for bit" in out[4]
    assert "PASS" in out[5]
    assert "#define HS_DEFAULT_CF_B_BITS" in (tour / "hs_defaults.h").read_text()
    assert list((tour / "snapshots").glob("*/*-before-push.json"))
    SUMMARY.append("README tour: info, calibrate, tune, push, verify, export on sample_logs/paper-10min.mcap: all ran")
