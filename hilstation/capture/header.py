"""The metadata a capture begins with (docs/log-format.md): how it was recorded, the board, its parameters
and the host. Written once, by the recorder, before the first sample."""

from __future__ import annotations

import getpass
import platform
import shlex
import socket
import sys
import time
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

import mcap
import serial

from hilstation import __version__
from hilstation.device import DeviceSession
from hilstation.device.params import describe_table
from hilstation.log import layout
from hilstation.protocol import PARAMS_BY_ID, from_bits
from hilstation.protocol.messages import DeviceInfo
from hilstation.transport.usb import UsbIdentity

if TYPE_CHECKING:
    from hilstation.capture.recorder import CaptureOptions


def capture_record(o: CaptureOptions, identity: UsbIdentity | None) -> dict[str, Any]:
    """How the capture was recorded: the options, the port's USB identity, the command as typed."""
    return {
        "format_version": layout.FORMAT_VERSION,
        "started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "port": o.port,
        "usb": identity.describe() if identity else "none",
        "duration_s": o.duration_s,
        "label": o.label,
        "notes": o.notes,
        "raw_frames": o.raw_frames,
        "reconnect_timeout_s": o.reconnect_timeout_s,
        "log_time": "device" if o.device_clock else "host",
        "command": shlex.join(["hilstation", *sys.argv[1:]]),  # as typed, whichever way it was started
    }


def device_record(info: DeviceInfo) -> dict[str, Any]:
    """The board's HELLO answer, its uid in hex."""
    rec = {k: v for k, v in asdict(info).items() if k != "device_uid"}
    rec["device_uid"] = info.device_uid.hex()
    return rec


def parameter_record(session: DeviceSession) -> dict[str, Any]:
    """The board's parameter values by name, and its whole table (_table) as described by the board."""
    values: dict[str, Any] = {}
    table = []
    for p in describe_table(session):  # a table that contradicts the board's param_count: DeviceClaimError
        d, v = p.description, p.value
        value = from_bits(p.type, v.value_bits)
        values[d.name] = value
        table.append(
            {
                "id": d.param_id,
                "name": d.name,
                "unit": d.unit,
                "type": d.param_type,
                "value_bits": v.value_bits,
                "value": value,
                "generation": v.generation,
                "known_to_host": d.param_id in PARAMS_BY_ID,
            }
        )
    return {**values, "_table": table}


def host_record() -> dict[str, Any]:
    """The machine and the versions that recorded the capture."""
    return {
        "hostname": socket.gethostname(),
        "user": getpass.getuser(),
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "hilstation": __version__,
        "pyserial": getattr(serial, "__version__", "?"),
        "mcap": getattr(mcap, "__version__", "?"),
    }
