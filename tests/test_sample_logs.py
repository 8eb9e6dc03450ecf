"""sample_logs/: made again by tools/make_sample_logs.py to the same content, holding its sources bit for bit."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from hilstation.log.reader import load_capture
from tests.conftest import ROOT
from tests.sample_logs import SAMPLE_LOGS, rebuild_sources, sha256

SCRIPT = ROOT / "tools" / "make_sample_logs.py"
CONVERTED = sorted(p for p in SAMPLE_LOGS.glob("*.mcap") if load_capture(p).meta("hilstation.source"))
SIMULATED = sorted(set(SAMPLE_LOGS.glob("*.mcap")) - set(CONVERTED))


def run_script(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=600, check=False
    )


@pytest.mark.slow
def test_the_simulated_captures_are_made_again_with_the_same_samples_events_and_records() -> None:
    proc = run_script("--only", "sim", "--check")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count("same samples, events and records") == len(SIMULATED) == 3


@pytest.mark.parametrize("capture", CONVERTED, ids=lambda p: p.name)
def test_a_converted_recording_holds_its_source_files_bit_for_bit(capture: Path, tmp_path: Path) -> None:
    files = load_capture(capture).meta("hilstation.source")["files"]
    rebuilt = rebuild_sources(capture, tmp_path)
    assert [sha256(p) for p in rebuilt] == [f["sha256"] for f in files]  # the sha256 the conversion recorded


@pytest.mark.slow
def test_the_conversions_are_made_again_byte_for_byte_from_their_sources(tmp_path: Path) -> None:
    for capture in CONVERTED:
        rebuild_sources(capture, tmp_path)  # the public data sets' files, as they were
    proc = run_script("--only", "real", "--check", "--realdata", str(tmp_path))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count("the same bytes") == len(CONVERTED) == 9


def test_the_readme_lists_every_file_with_its_size_and_licence() -> None:
    readme = (SAMPLE_LOGS / "README.md").read_text()
    for path in sorted(SAMPLE_LOGS.glob("*.mcap")):
        m = re.search(rf"`{re.escape(path.name)}` \| ([\d.]+) MB", readme)
        assert m, path.name
        assert abs(float(m.group(1)) - path.stat().st_size / 1e6) < 0.02, path.name
    for licence in (SAMPLE_LOGS / "LICENSES").iterdir():
        assert f"LICENSES/{licence.name}" in readme
    assert all(p.suffix in (".mcap", ".md", ".txt") for p in SAMPLE_LOGS.rglob("*") if p.is_file())
    assert sum(p.stat().st_size for p in SAMPLE_LOGS.glob("*.mcap")) < 15e6  # small enough for every clone


def test_nothing_in_the_repository_reaches_outside_it() -> None:
    """A clone has nothing beside it: code, tests, tools and build files refer only to what the tree holds."""
    outside = re.compile(r"\.\./shared|[\"']shared[\"']|ROOT\.parent|parents\[\d\]\.parent")
    offenders = []
    for path in ROOT.rglob("*"):
        rel = path.relative_to(ROOT)
        if rel.parts[0] in (".venv", ".git") or "build" in rel.parts or not path.is_file() or path == Path(__file__):
            continue
        if path.suffix in (".py", ".sh", ".toml", ".c", ".h") or path.name in ("Makefile", "run"):
            text = path.read_text(errors="replace")
            offenders += [f"{rel}:{n}" for n, line in enumerate(text.splitlines(), 1) if outside.search(line)]
    assert offenders == [], offenders
