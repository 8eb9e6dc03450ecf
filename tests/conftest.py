"""Shared test fixtures and paths."""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import pytest

from hilstation.cli.main import BLAS_THREADS_ENV

# Textual's animations (a tab's underline, a scroll) jump to their end: what a test asserts is the state they end
# in, and run_test's pilot waited out every one (a tenth of the TUI tests' CPU, a third of their time). Set before
# Textual is imported (it reads the variable once); the TUI run by hand still animates
os.environ.setdefault("TEXTUAL_ANIMATIONS", "none")
# The tests' own numerics (the workers, and every process they start) with the BLAS threads a hilstation command
# runs with (hilstation/cli/main.py): three workers on two cores, each with a spinning thread pool, lost an eighth
# of their CPU to them
for _name, _value in BLAS_THREADS_ENV.items():
    os.environ.setdefault(_name, _value)

from tests.sim_process import SimProcess, StartSim  # noqa: E402 (it loads numpy: after the settings above)

T = TypeVar("T")

ROOT = Path(__file__).resolve().parents[1]
PROTO = ROOT / "firmware_proto"
VECTORS = PROTO / "vectors"


# What a test costs decides its tier: a plain `pytest` (the fast tier, run after each change) leaves out the tests
# marked with these; `pytest --full` (tools/test.sh, CI) runs every test. Marked per module or per test.
COSTLY_MARKERS = {
    "slow": "3 s and more: the CLI against a board process over a pty, whole workflows, accelerated hours",
    "benchmark": "runs a benchmarks/ script in its own interpreter and checks its figures",
    "hardware_emulation": "the firmware's ARM binary on QEMU's emulated Cortex-M3",
    "browser": "renders the report page in a real browser (chromium)",
}
# Parallel workers (pytest-xdist, `-n auto` in addopts): one more than the cores. Measured on the 2-core CI
# machine (shared with other jobs), the fast tier took 104, 97, 102 and 106 s with 2, 3, 4 and 6 workers: it is
# CPU-bound; the one more keeps a core busy while a worker waits on a board over a pty or on QEMU.
# PYTEST_XDIST_AUTO_NUM_WORKERS or -n N overrides; -n 0 runs in one process.
EXTRA_WORKERS = 1


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--full",
        action="store_true",
        help="the full tier: also the tests marked " + ", ".join(COSTLY_MARKERS) + " (tools/test.sh runs it)",
    )


# A test that mostly waits on a board's clock (real time over a pty) leaves its core idle; xdist hands out
# tests in collection order, so a module of them ran on every worker at once and left the 2-core machine up to
# 88% idle for half a minute (vmstat beside a per-test timeline). Marked per module, they are spread evenly
# through the run instead. Only for modules without module-scoped fixtures (a module split up sets those up
# again).
WAITS_MARKER = "waits: mostly waits on a board's clock; spread through the run (tests/conftest.py)"


def _round_robin_by_module(items: list[pytest.Item]) -> list[pytest.Item]:
    """One of each module's in turn (each module's in its order): a module's last test is not left for the end of
    the run, where a long one would be all that runs."""
    by_module: dict[str, list[pytest.Item]] = {}
    for item in items:
        by_module.setdefault(item.nodeid.split("::")[0], []).append(item)
    queues = list(by_module.values())
    return [q[k] for k in range(max(map(len, queues), default=0)) for q in queues if k < len(q)]


def spread_waiting(items: list[pytest.Item]) -> list[pytest.Item]:
    """items with those marked `waits` placed evenly among the others, the others in their order, the waiting
    ones taken a module at a time in turn."""
    waiting = _round_robin_by_module([item for item in items if item.get_closest_marker("waits")])
    others = [item for item in items if not item.get_closest_marker("waits")]
    if not waiting or not others:
        return items
    out: list[pytest.Item] = []
    step = len(others) / len(waiting)
    w = 0
    for k, item in enumerate(others):
        out.append(item)
        while w < len(waiting) and (w + 0.5) * step <= k + 1:
            out.append(waiting[w])
            w += 1
    return out + waiting[w:]


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The fast tier: deselect the costly tests unless --full, or a -m expression chooses by marker itself (a test
    named on the command line, PATH::NAME, runs whatever it costs). Then the waiting tests spread out."""
    _choose_tier(config, items)
    items[:] = spread_waiting(items)


def _choose_tier(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--full") or config.getoption("markexpr"):
        return
    named = {arg.split("[")[0] for arg in config.args if "::" in arg}  # a test asked for by name always runs
    costly = [
        item
        for item in items
        if any(item.get_closest_marker(name) for name in COSTLY_MARKERS) and item.nodeid.split("[")[0] not in named
    ]
    if costly:
        chosen = set(costly)
        config.hook.pytest_deselected(items=costly)
        items[:] = [item for item in items if item not in chosen]


def pytest_report_header(config: pytest.Config) -> str:
    if config.getoption("--full") or config.getoption("markexpr"):
        return "hilstation tier: full" if config.getoption("--full") else "hilstation tier: chosen by -m"
    return f"hilstation tier: fast (without the tests marked {', '.join(COSTLY_MARKERS)}; --full runs them)"


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config: pytest.Config) -> int | None:
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS"):
        return None  # xdist's own reads it
    return len(os.sched_getaffinity(0)) + EXTRA_WORKERS


def pytest_configure(config: pytest.Config) -> None:
    """The run's own config and state homes (recent ports, simulated boards' flash), inherited by every
    CLI child: a test neither reads the user's nor leaves its ports and flash files in them. Each xdist
    worker has its own. And the cost markers, declared here once (--strict-markers refuses any other)."""
    for name, why in COSTLY_MARKERS.items():
        config.addinivalue_line("markers", f"{name}: {why} (the full tier only: pytest --full)")
    config.addinivalue_line("markers", WAITS_MARKER)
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


@pytest.fixture
def sim_factory() -> Iterator[type[SimProcess]]:
    started: list[SimProcess] = []

    class Tracked(SimProcess):
        def __init__(self, *args: str, link: Path | None = None, stats_json: Path | None = None) -> None:
            super().__init__(*args, link=link, stats_json=stats_json)
            started.append(self)

    yield Tracked
    for p in started:
        p.stop()


@pytest.fixture
def sims(sim_factory: type[SimProcess], tmp_path: Path) -> StartSim:
    """sims(*ARGS): `hilstation sim --flash none ARGS` on a pty behind a stable symlink, tmp_path/imu0 (its
    `link`), its link statistics in tmp_path/sim-stats.json (stats() once stopped); stopped after the test."""

    def start(*args: str) -> SimProcess:
        sim = sim_factory("--flash", "none", *args, link=tmp_path / "imu0", stats_json=tmp_path / "sim-stats.json")
        assert sim.next_path().startswith("/dev/pts/")
        return sim

    return start


def sim_capture(out: Path, profile: str, duration: str, seed: int = 1) -> Path:
    """`hilstation capture` of an accelerated simulated board (no flash file) to out."""
    port = f"sim://?profile={profile}&seed={seed}&speed=max&flash=none"
    proc = hilstation("capture", "--port", port, "--duration", duration, "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out


def made_once(tmp_path_factory: pytest.TempPathFactory, name: str, make: Callable[[Path], object]) -> Path:
    """The folder `name`, filled by make(folder) once for the whole run and shared by every xdist worker: the first
    to ask makes it while the others wait on a lock, then all read it (a capture, a build: seconds of CPU each
    that every worker made again). A make that fails leaves no mark, so the next to ask tries again. What is in
    the folder is read, never written, by the tests that share it."""
    base = tmp_path_factory.getbasetemp()
    shared = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "made-once"
    shared.mkdir(exist_ok=True)
    folder, done = shared / name, shared / f"{name}.done"
    with (shared / f"{name}.lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(folder, ignore_errors=True)  # what a failed make left
            folder.mkdir()
            make(folder)
            done.touch()
    return folder


def sim_capture_once(tmp_path_factory: pytest.TempPathFactory, name: str, profile: str, duration: str) -> Path:
    """sim_capture to `name`, made once for the whole run (made_once) and read by every worker."""
    return made_once(tmp_path_factory, name, lambda folder: sim_capture(folder / name, profile, duration)) / name


@pytest.fixture(scope="session")
def paper_hour(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One accelerated hour of the simulated paper board (seed 1), captured once for the whole run: calibrate
    and tune read it, and nothing writes to it."""
    return sim_capture_once(tmp_path_factory, "paper-1h.mcap", "paper", "1h")


THERMAL_CHAMBER_PORT = "sim://?profile=itg3200-adxl345&thermal=heat-cool&seed=1&speed=max&flash=none"


def thermal_chamber_capture(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """55 minutes of the itg3200-adxl345 board through the simulator's heat-cool program (5 -> 45 -> 5 degC), made
    once for the whole run (about 16 s)."""

    def make(folder: Path) -> None:
        out = str(folder / "c.mcap")
        proc = hilstation("capture", "--port", THERMAL_CHAMBER_PORT, "--duration", "55m", "--out", out, "--quiet")
        assert proc.returncode == 0, proc.stderr

    return made_once(tmp_path_factory, "heat-cool-55m", make) / "c.mcap"


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


# Lines a test wants in the closing summary of the run (code sizes, fuzz byte counts).
SUMMARY: list[str] = []


def pytest_sessionfinish(session: pytest.Session) -> None:
    """An xdist worker hands its SUMMARY lines to the controller, which prints the summary."""
    workeroutput = getattr(session.config, "workeroutput", None)
    if workeroutput is not None:
        workeroutput["hilstation_summary"] = list(SUMMARY)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node: Any, error: object) -> None:
    SUMMARY.extend(getattr(node, "workeroutput", {}).get("hilstation_summary", []))


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if SUMMARY:
        terminalreporter.section("hilstation figures")
        for line in SUMMARY:
            terminalreporter.write_line(line)
