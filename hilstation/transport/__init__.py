"""Opening serial ports by URL or path: real ports, sockets, ptys and the simulated board (sim://).

Every command that talks to a board goes through open_port(), so `sim://...` works wherever
`/dev/ttyACM0` does.
"""

from __future__ import annotations

import errno

import serial

from hilstation.errors import HilstationError

_HANDLERS = "hilstation.transport"


class PortError(HilstationError):
    """A port cannot be opened or stopped working.

    Example: /dev/ttyACM0 does not exist, is busy, or the board was unplugged.
    """

    exit_code = 3


def register_sim() -> None:
    """Make pyserial's serial_for_url() understand sim:// (handler: hilstation.transport.protocol_sim)."""
    if _HANDLERS not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(_HANDLERS)


def open_port(url: str, *, baudrate: int = 115200, timeout: float | None = 0.05) -> serial.SerialBase:
    """Open a port: a device path, a pty path, socket://HOST:PORT or sim://?OPTIONS."""
    register_sim()
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=timeout, write_timeout=2.0)
    except (serial.SerialException, OSError, ValueError) as exc:
        raise PortError(f"cannot open {url}: {exc}{_hint(url, exc)}") from exc


def _hint(url: str, exc: BaseException) -> str:
    """What to do about an error the user can fix (pyserial keeps the OS errno on its exception)."""
    if getattr(exc, "errno", None) == errno.EACCES:
        return (
            f"; your user may not use it: add yourself to its group (`ls -l {url}` shows it, usually dialout: "
            "`sudo usermod -aG dialout $USER`, then log in again; docs/firmware.md has a udev rule)"
        )
    return ""
