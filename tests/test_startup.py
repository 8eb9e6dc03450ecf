"""Start-up: a command loads only what it needs (scipy, Qt and Textual only where they do work)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.sample_logs import PAPER_10MIN

HEAVY = (
    "numpy",
    "scipy",
    "PySide6",
    "pyqtgraph",
    "textual",
    "serial",
    "mcap",
    "zstandard",
    "numba",
    "rosbags",
    "pyarrow",
)


def imported(*args: str) -> set[str]:
    """Top-level packages a real `hilstation ARGS` run imported (from python -X importtime)."""
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "hilstation", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    names = set()
    for line in proc.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            names.add(line.rsplit("|", 1)[1].strip().split(".")[0])
    return names


@pytest.mark.parametrize(
    ("args", "allowed"),
    [
        (("--version",), set()),
        (("--help",), set()),
        # info reads a finished capture's summary section with mcap's reader (about 35 ms to import), not its samples
        (("info", str(PAPER_10MIN)), {"numpy", "zstandard", "mcap"}),
        (("info", str(PAPER_10MIN), "--json"), {"numpy", "zstandard", "mcap"}),
        (("capture", "--help"), {"numpy", "serial", "mcap", "zstandard"}),
        (("push", "--help"), {"serial"}),
        (("export", "--help"), set()),
        (("protocol", "show"), set()),
        (("import", "--help"), {"numpy", "mcap", "zstandard"}),
        (("convert", "--help"), {"numpy", "zstandard"}),  # rosbags and pyarrow only for their formats
        (("tui", "--help"), set()),
    ],
)
def test_a_command_loads_only_what_it_needs(args: tuple[str, ...], allowed: set[str]) -> None:
    loaded = imported(*args) & set(HEAVY)
    assert loaded <= allowed, f"hilstation {' '.join(args)} loaded {sorted(loaded - allowed)}"


@pytest.mark.slow
def test_the_full_parser_of_every_command_still_builds() -> None:
    """Only the chosen command's module is imported: each one's --help must work on its own."""
    from hilstation.cli.main import COMMANDS

    for name in COMMANDS:
        proc = subprocess.run(
            [sys.executable, "-m", "hilstation", name, "--help"],
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert proc.returncode == 0 and proc.stdout.startswith(f"usage: hilstation {name}"), (name, proc.stderr)
