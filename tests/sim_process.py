"""The one way the tests start a simulated board process: `hilstation sim ARGS` in a child process.

    sim = SimProcess("--speed", "max", "--flash", "none", link=tmp / "imu0", stats_json=tmp / "stats.json")
    port = sim.next_path()          # waits for the line announcing its port (a pty, or socket:// with --tcp)
    ...
    status, stderr = sim.stop()     # SIGTERM, then a kill if it does not stop
    sim.stats()                     # what --stats-json wrote at exit (the link's truth: what it delivered)

Tests take the `sim_factory` fixture (tests/conftest.py), which stops every board it started, or `sims`, which
starts one without a flash file behind a stable link, tmp_path/imu0, its link statistics in tmp_path/sim-stats.json.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any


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


def announced(proc: subprocess.Popen[str], pattern: str, timeout_s: float) -> str | None:
    """The first group of the next stdout line of a device process matching pattern (the line announcing its
    port); None if its output ends or timeout_s passes first."""
    assert proc.stdout is not None
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        m = re.search(pattern, line)
        if m:
            return m.group(1)
    return None


class SimProcess:
    """`hilstation sim ARGS` in a child process; next_path() waits for the line announcing its port.

    link: `--link PATH`, a stable symlink to its pty (kept across a simulated unplug);
    stats_json: `--stats-json PATH`, read back by stats() once it stopped."""

    def __init__(self, *args: str, link: Path | None = None, stats_json: Path | None = None) -> None:
        self.link = link
        self.stats_path = stats_json
        options = [*(["--link", str(link)] if link else []), *(["--stats-json", str(stats_json)] if stats_json else [])]
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "hilstation", "sim", *options, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )

    def next_path(self, timeout_s: float = 20.0) -> str:
        """The port of the next line announcing one (`... on /dev/pts/N`); fails with its stderr if none."""
        path = announced(self.proc, r" on (\S+)", timeout_s)
        if path is None:
            raise AssertionError(f"no port announced; stderr: {self.stop()[1]}")
        return path

    def stop(self) -> tuple[int, str]:
        return terminate(self.proc)

    def stats(self) -> dict[str, Any]:
        """What --stats-json wrote at exit ({} if nothing was written); stop() first."""
        if self.stats_path is None or not self.stats_path.exists():
            return {}
        stats: dict[str, Any] = json.loads(self.stats_path.read_text())
        return stats


# the `sims` fixture (tests/conftest.py): sims(*ARGS) starts `hilstation sim --flash none ARGS` behind tmp_path/imu0
StartSim = Callable[..., SimProcess]
