"""The LPC1768 image on the emulated mbed (`hilstation emu`), for the tests: built once per run, started as the
user starts it, its pty announced on stdout; a board answers HELLO before start() returns.

    image, models = lpc1768_build(tmp_path_factory)
    board = EmuBoard.start(image, models, tmp_path, sensors=feed, faults=("absent=gyro",))
    ... board.link (a stable path to its pty) ...
    code, stderr = board.stop()     # SIGTERM; the exit line and the stats
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import made_once
from tests.fw.device import START_S, make, wait_until_ready
from tests.sim_process import announced, terminate


def lpc1768_build(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """`make lpc1768-bin emu-models` once for the run: (the .bin, the sensor models' library)."""
    folder = made_once(tmp_path_factory, "lpc1768-emu-build", lambda d: make(d, "lpc1768-bin", "emu-models"))
    return folder / "hs_fw_lpc1768.bin", folder / "libhs_sensor_models.so"


class EmuBoard:
    """A `hilstation emu` process; `path` its pty, `link` a symlink to it, `stats()` its --stats-json."""

    def __init__(self, proc: subprocess.Popen[str], link: Path, stats_path: Path) -> None:
        self.proc, self.link, self.stats_path = proc, link, stats_path
        self.path = str(link)

    @classmethod
    def start(
        cls,
        image: Path,
        models: Path,
        folder: Path,
        *,
        sensors: Path | None = None,
        flash: Path | None = None,
        faults: tuple[str, ...] = (),
        speed: str = "1",
        ready: bool = True,
        name: str = "emu",
        drive: Path | None = None,
    ) -> EmuBoard:
        link, stats = folder / f"{name}-pty", folder / f"{name}-stats.json"
        cmd = [sys.executable, "-m", "hilstation", "emu", str(image), "--models", str(models), "--link", str(link)]
        cmd += ["--flash", str(flash or folder / f"{name}.flash"), "--speed", speed, "--stats-json", str(stats)]
        cmd += ["--sensors", str(sensors)] if sensors else []
        cmd += ["--drive", str(drive)] if drive else []
        for fault in faults:
            cmd += ["--fault", fault]
        proc = subprocess.Popen(
            cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        board = cls(proc, link, stats)
        try:
            if announced(proc, r" on (/dev/\S+)", START_S) is None:
                raise AssertionError(f"hilstation emu announced no pty: {board.stop()[1]}")
            if ready:
                wait_until_ready(str(link), START_S)
        except BaseException:
            board.stop()
            raise
        return board

    def stop(self) -> tuple[int, str]:
        return terminate(self.proc)

    def stats(self) -> dict[str, Any]:
        return dict(json.loads(self.stats_path.read_text()))
