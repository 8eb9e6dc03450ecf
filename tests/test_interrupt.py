"""Ctrl-C at any moment, start-up included: one line on stderr and exit 130, never a traceback.

A terminal's Ctrl-C sends SIGINT to the whole foreground process group, so each command here runs in a
process group of its own and the signal goes to the group (tune's worker processes get it too). The moments
are events, not delays: the N-th numerical library the process has mapped (while numpy and scipy load, where a
user once saw a KeyboardInterrupt traceback), and the work itself once everything has loaded.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.conftest import poll_until
from tests.sample_logs import PAPER_10MIN

_NUMERIC = ("/numpy", "/scipy", "/zstandard", "/mcap")


@pytest.fixture(autouse=True)
def _foreground_job() -> Iterator[None]:
    """What a shell gives a foreground job: SIGINT not ignored. A test run started in the background (as CI may
    start it) inherits SIGINT ignored, its children would too, and Python honours that; a handler of ours
    instead is reset to the default in the child at exec."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def numeric_libraries(pid: int) -> int:
    """How many shared objects of numpy, scipy and the capture libraries the process has mapped so far."""
    try:
        maps = Path(f"/proc/{pid}/maps").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return 0
    return len({line.split()[-1] for line in maps.splitlines() if ".so" in line and any(m in line for m in _NUMERIC)})


def interrupt_when(args: list[str], loaded: int, cwd: Path) -> subprocess.CompletedProcess[str]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "hilstation", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=cwd,
        start_new_session=True,  # its own process group, as a shell gives a foreground job
    )
    try:
        poll_until(
            lambda: proc.poll() is not None or numeric_libraries(proc.pid) >= loaded,
            120,
            f"{loaded} libraries loaded",
            interval_s=0.001,
        )
        assert proc.poll() is None, "the command finished before the moment came: the test needs a longer job"
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


# numpy alone maps about 5 libraries, scipy's special and fft bring the count to about 42 (calibrate), the last
# of them about a second before the command ends
@pytest.mark.parametrize("loaded", [1, 4, 12, 25, 34, 40])
def test_ctrl_c_while_calibrate_starts_or_works(loaded: int, tmp_path: Path) -> None:
    proc = interrupt_when(["calibrate", str(PAPER_10MIN), "--out", str(tmp_path / "r.json")], loaded, tmp_path)
    assert (proc.returncode, proc.stderr) == (130, "hilstation: interrupted\n"), proc.stderr
    assert not (tmp_path / "r.json").exists()  # nothing half-written


def test_ctrl_c_while_tune_runs_its_worker_processes(tmp_path: Path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "hilstation", "tune", str(PAPER_10MIN), "--record", str(tmp_path / "r.json")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
    poll_until(lambda: proc.poll() is not None or children.read_text().split(), 120, "the worker processes")
    assert proc.poll() is None, "tune finished before its workers were seen"
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert (proc.returncode, err) == (130, "hilstation: interrupted\n"), err  # the workers said nothing
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("loaded", [1, 6])
def test_ctrl_c_while_a_capture_starts(loaded: int, tmp_path: Path) -> None:
    out = tmp_path / "c.mcap"
    port = "sim://?speed=max&flash=none"
    proc = interrupt_when(["capture", "--port", port, "--duration", "1h", "--out", str(out)], loaded, tmp_path)
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") <= 1


_UNRAISABLE = """
import signal, sys, weakref
from hilstation.cli import main as m
signal.signal(signal.SIGINT, m._on_sigint)
sys.unraisablehook = m._unraisable(sys.unraisablehook)
class Held:
    def __del__(self):
        if sys.argv[1] == "del":
            signal.raise_signal(signal.SIGINT)
def callback(_):
    signal.raise_signal(signal.SIGINT)
held = Held()
ref = weakref.ref(held, callback if sys.argv[1] == "weakref" else None)
del held
try:
    for _ in range(10**7):
        pass
    print("went on")
except KeyboardInterrupt:
    print("interrupted")
"""


@pytest.mark.parametrize("where", ["weakref", "del"])
def test_a_ctrl_c_where_python_cannot_raise_it_still_stops_the_program(where: str) -> None:
    # where a KeyboardInterrupt comes out of a callback of the import system's module locks (a busy machine's
    # Ctrl-C during calibrate's start-up), Python prints "Exception ignored" and goes on: the command exited 0
    proc = subprocess.run(
        [sys.executable, "-c", _UNRAISABLE, where], capture_output=True, text=True, timeout=60, check=False
    )
    assert (proc.stdout, proc.stderr) == ("interrupted\n", ""), proc.stderr
