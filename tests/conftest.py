"""Shared test fixtures and paths."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import pytest

T = TypeVar("T")

ROOT = Path(__file__).resolve().parents[1]
PROTO = ROOT / "firmware_proto"
VECTORS = PROTO / "vectors"


def pytest_configure(config: pytest.Config) -> None:
    """The run's own config and state homes (recent ports, simulated boards' flash), inherited by every
    CLI child: a test neither reads the user's nor leaves its ports and flash files in them."""
    home = Path(tempfile.mkdtemp(prefix="hilstation-test-home-"))
    os.environ["XDG_CONFIG_HOME"] = str(home / "config")
    os.environ["XDG_STATE_HOME"] = str(home / "state")
    config.add_cleanup(lambda: shutil.rmtree(home, ignore_errors=True))


def load_vectors(name: str) -> Any:
    return json.loads((VECTORS / name).read_text())


def hilstation(*args: str, cwd: Path | None = None, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    """The real CLI in a child process (`python -m hilstation ARGS`), its output captured."""
    return subprocess.run(
        [sys.executable, "-m", "hilstation", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
        cwd=cwd,
    )


def poll_until(predicate: Callable[[], T | None], timeout_s: float, what: str, interval_s: float = 0.02) -> T:
    """Wait for an event that has no notification of its own (a file growing, a process catching a signal):
    look every interval_s until predicate() is truthy and return it. timeout_s only bounds a hang, so make it
    generous: a busy machine may take many times the usual."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(interval_s)


def terminate(proc: subprocess.Popen[str], timeout_s: float = 20.0) -> tuple[int, str]:
    """SIGTERM a child (a device process), wait, kill it if it does not stop; (exit status, its stderr)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return proc.returncode, err or ""


class SimProcess:
    """`hilstation sim ARGS` in a child process; next_path() waits for the line announcing its port."""

    def __init__(self, *args: str) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hilstation", "sim", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def next_path(self, timeout_s: float = 20.0) -> str:
        assert self.proc.stdout is not None
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            m = re.search(r" on (\S+)", line)
            if m:
                return m.group(1)
        raise AssertionError(f"no port announced; stderr: {self.stop()[1]}")

    def stop(self) -> tuple[int, str]:
        return terminate(self.proc)


@pytest.fixture
def sim_factory() -> Iterator[type[SimProcess]]:
    started: list[SimProcess] = []

    class Tracked(SimProcess):
        def __init__(self, *args: str) -> None:
            super().__init__(*args)
            started.append(self)

    yield Tracked
    for p in started:
        p.stop()


def sim_capture(out: Path, profile: str, duration: str, seed: int = 1) -> Path:
    """`hilstation capture` of an accelerated simulated board (no flash file) to out."""
    port = f"sim://?profile={profile}&seed={seed}&speed=max&flash=none"
    proc = hilstation("capture", "--port", port, "--duration", duration, "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="session")
def paper_hour(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One accelerated hour of the simulated paper board (seed 1), captured once for the whole run: calibrate
    and tune read it, and nothing writes to it."""
    return sim_capture(tmp_path_factory.mktemp("paper") / "paper-1h.mcap", "paper", "1h")


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


# Lines a test wants in the closing summary of the run (code sizes, fuzz byte counts).
SUMMARY: list[str] = []


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if SUMMARY:
        terminalreporter.section("hilstation figures")
        for line in SUMMARY:
            terminalreporter.write_line(line)
