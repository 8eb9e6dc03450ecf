"""Where a board can be: the serial ports the OS lists, the simulated board's presets, recent ports.

Recent ports are kept in $XDG_CONFIG_HOME/hilstation/recent-ports.json (~/.config when unset), newest
first; a damaged file is treated as empty and rewritten, never a reason not to connect.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

from hilstation.transport.usb import serial_ports
from hilstation.user_files import try_json

RECENT_KEPT = 8


@dataclass(frozen=True, slots=True)
class PortChoice:
    """One line of a port picker. kind: "serial", "sim" or "recent"."""

    url: str
    kind: str
    label: str
    vid_pid: str = ""
    serial_number: str = ""
    description: str = ""


# sim:// alone is the paper board in real time (hilstation.sim.options): the presets say only what differs
SIM_PRESETS: tuple[PortChoice, ...] = (
    PortChoice("sim://", "sim", "paper board (ITG-3200 + ADXL345), real time"),
    PortChoice("sim://?speed=10", "sim", "paper board, 10x real time"),
    PortChoice("sim://?motion=tumble:dwell=12,move=4&speed=4", "sim", "paper board turned through 12 poses"),
    PortChoice("sim://?corrupt=2e-4&disconnect=20:3", "sim", "paper board on a bad cable (noise, unplug)"),
    PortChoice("sim://?profile=ideal", "sim", "ideal sensors (no noise, no bias)"),
)


def recent_path() -> Path:
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "hilstation" / "recent-ports.json"


def recent_ports(path: Path | None = None) -> list[str]:
    """The ports connected to before, newest first (empty when none or the file is unreadable)."""
    try:
        data = try_json((path or recent_path()).read_bytes())
    except OSError:
        return []
    return [p for p in data if isinstance(p, str)][:RECENT_KEPT] if isinstance(data, list) else []


def remember_port(url: str, path: Path | None = None) -> None:
    """Put url first in the recent ports (best effort: a read-only home is not an error)."""
    path = path or recent_path()
    ports = [url, *[p for p in recent_ports(path) if p != url]][:RECENT_KEPT]
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(ports, indent=1) + "\n")
        tmp.replace(path)
    except OSError:
        pass


def port_choices(recent_file: Path | None = None) -> list[PortChoice]:
    """Serial ports (an mbed says so), then the simulated presets, then recent ports not listed above."""
    out = [
        PortChoice(
            p.device,
            "serial",
            ("mbed " if p.is_mbed else "") + (p.description or p.device),
            p.vid_pid,
            p.serial_number or "",
            p.description,
        )
        for p in serial_ports()
    ]
    out.extend(SIM_PRESETS)
    listed = {c.url for c in out}
    out.extend(PortChoice(url, "recent", "used before") for url in recent_ports(recent_file) if url not in listed)
    return out
