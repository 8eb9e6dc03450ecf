"""A capture whose output path stops naming its file while it records (issue 31, point 2).

The folder removed under a running capture used to end "complete", exit 0, with every sample in an unlinked
inode that the process's exit then freed. The capture checks at each flush (every second) and at its end that
its path still names the open file: a deleted file stops it with one line and exit 5; a moved one is finished
and named where it now is, exit 5. The real CLI against the simulated board over a pty.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from hilstation.log.reader import load_capture
from tests.capture.test_capture_e2e import HILSTATION, samples_on_disk
from tests.conftest import poll_until
from tests.sim_process import SimProcess, StartSim

pytestmark = pytest.mark.slow  # captures over a pty at 5x real time, their output path changed under them


def _start(sim: SimProcess, out: Path, duration: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [*HILSTATION, "capture", "--port", str(sim.link), "--duration", duration, "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_the_output_folder_removed_while_recording_stops_the_capture_with_exit_5(
    tmp_path: Path, sims: StartSim
) -> None:
    sim = sims("--speed", "5")
    folder = tmp_path / "runs"
    folder.mkdir()
    out = folder / "run.mcap"
    proc = _start(sim, out, "1h")  # 12 minutes of wall time: it must stop by itself, long before
    poll_until(lambda: samples_on_disk(out) > 200, 120, "the capture to be recording")
    shutil.rmtree(folder)
    _stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 5, stderr
    assert stderr.count("\n") == 1 and stderr.startswith(f"hilstation: error: {out} was deleted while recording")
    assert "they are in no file now; the capture stopped" in stderr and "Traceback" not in stderr
    assert not folder.exists()  # nothing made again in its place


def test_a_capture_moved_while_recording_is_finished_and_named_where_it_is(tmp_path: Path, sims: StartSim) -> None:
    sim = sims("--speed", "5")
    folder = tmp_path / "runs"
    folder.mkdir()
    out = folder / "run.mcap"
    proc = _start(sim, out, "20s")  # 4 s of wall time
    poll_until(lambda: samples_on_disk(out) > 200, 120, "the capture to be recording")
    moved = tmp_path / "elsewhere"
    folder.rename(moved)
    _stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 5, stderr
    assert stderr.count("\n") == 1
    assert f"{out} no longer names the capture: the file was moved to {moved / 'run.mcap'}" in stderr
    c = load_capture(moved / "run.mcap")  # finished where it went: index, summary, every sample
    assert c.truncated is None and c.samples.size == 2000 and c.meta("hilstation.summary")["reason"] == "complete"


def test_a_capture_whose_path_stays_is_complete_with_exit_0(tmp_path: Path, sims: StartSim) -> None:
    sim = sims("--speed", "5")
    out = tmp_path / "run.mcap"
    proc = _start(sim, out, "5s")
    _stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert load_capture(out).samples.size == 500
