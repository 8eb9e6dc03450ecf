"""The two device implementations behind one interface, each on a real pty: the Python simulator
(`hilstation sim`) and the C firmware core's host build (`hs_fw_host`). The same host code talks to both."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from hilstation.sim.feed import encode_records
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator
from tests.sim_process import announced, terminate


def sensor_file(
    path: Path, n: int = 60_000, seed: int = 1, *, profile: str = "paper", thermal: str | None = None
) -> Path:
    """n samples of a board's sensors (the paper board's by default; thermal: a die temperature program) as the
    C host reads them: 7 int16 per sample (LE)."""
    sim = SensorSimulator(load_profile(profile), seed=seed, thermal=thermal)
    with path.open("wb") as f:
        for start in range(0, n, 100_000):
            block = sim.next_block(min(100_000, n - start))
            f.write(encode_records(block.gyro_raw_lsb, block.accel_raw_lsb, block.temp_raw_lsb))
    return path


@dataclass
class Board:
    """One device process on a pty; `restart()` is a power cycle that keeps the flash file."""

    kind: str  # "sim" or "fw-host"
    workdir: Path
    fault_filter: bool = False
    unplug_on: str | None = None
    sim_args: tuple[str, ...] = ()  # more `hilstation sim` options (kind "sim"): other faults
    fw_args: tuple[str, ...] = ()  # more `hs_fw_host` options (kind "fw-host"), e.g. --speed
    fw_host: Path | None = None  # the built hs_fw_host (kind "fw-host")
    sensors: tuple[str, int, str | None, int] = ("paper", 1, None, 60_000)  # fw-host: profile, seed, thermal, n
    proc: subprocess.Popen[str] | None = None
    path: str = ""
    flash: Path = field(init=False)
    link: Path = field(init=False)

    def __post_init__(self) -> None:
        self.flash = self.workdir / f"{self.kind}-flash.bin"
        self.link = self.workdir / f"{self.kind}-port"  # a stable name, like a udev symlink, across outages

    def command(self) -> list[str]:
        if self.kind == "sim":
            cmd = [sys.executable, "-m", "hilstation", "sim", "--flash", str(self.flash), "--name", "loop"]
            cmd += ["--link", str(self.link)]
            if self.fault_filter:
                cmd += ["--filter-fault", "1"]
            if self.unplug_on:
                cmd += ["--unplug-on", self.unplug_on]
            return cmd + list(self.sim_args)
        assert self.fw_host is not None
        sensors = self.workdir / "sensors.bin"
        if not sensors.exists():
            profile, seed, thermal, n = self.sensors
            sensor_file(sensors, n, seed, profile=profile, thermal=thermal)
        cmd = [str(self.fw_host), "--flash", str(self.flash), "--sensors", str(sensors), "--link", str(self.link)]
        if self.fault_filter:
            cmd.append("--fault-filter")
        if self.unplug_on:
            cmd += ["--unplug-on", self.unplug_on]
        return cmd + list(self.fw_args)

    def start(self) -> str:
        self.proc = subprocess.Popen(self.command(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if announced(self.proc, r"(/dev/pts/\d+)", 30) is None:
            raise AssertionError(f"{self.kind}: no pty announced; stderr: {self.stop()}")
        self.path = str(self.link)
        return self.path

    def stop(self) -> str:
        if self.proc is None:
            return ""
        _, err = terminate(self.proc)
        self.proc = None
        return err

    def restart(self) -> str:
        self.stop()
        return self.start()
