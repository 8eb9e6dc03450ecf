"""Opening serial ports by URL or path: real ports, sockets, ptys and the simulated board (sim://).

Every command that talks to a board goes through open_port(), so `sim://...` works wherever
`/dev/ttyACM0` does.
"""

from __future__ import annotations

import errno
import os
import re
from pathlib import Path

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
    """Open a port: a device path, a pty path, socket://HOST:PORT or sim://?OPTIONS.

    A device or pty path is opened exclusively (pyserial's exclusive=True: an flock on the open port, held
    until it is closed): a second program on one board would split its stream between them, both
    believing they had all of it. URLs (socket://, sim://) are one connection each already."""
    register_sim()
    extra = {} if "://" in url else {"exclusive": True}
    try:
        return serial.serial_for_url(url, baudrate=baudrate, timeout=timeout, write_timeout=2.0, **extra)
    except (serial.SerialException, OSError, ValueError) as exc:
        if "exclusively lock" in str(exc):
            raise PortError(f"cannot open {url}: {holder_line(url)}") from exc
        raise PortError(f"cannot open {url}: {_reason(url, exc)}{_hint(url, exc)}") from exc


def _reason(url: str, exc: BaseException) -> str:
    """Why the open failed, once: pyserial says "[Errno 2] could not open port P: [Errno 2] No such file or
    directory: 'P'", the errno and the path twice; the OS's words for the errno are enough."""
    code = getattr(exc, "errno", None)
    if isinstance(code, int) and code in errno.errorcode:
        if code == errno.ENOENT and "://" not in url:
            return f"no such port; {ports_here()}"
        return os.strerror(code)
    text = re.sub(r"^\[Errno \d+\] ", "", str(exc))
    return re.sub(rf"(?i)^could not open port {re.escape(url)}: ", "", text)


def ports_here() -> str:
    """The serial ports the OS lists, as one clause (a user who mistyped a port sees which exist)."""
    from hilstation.transport.usb import serial_ports  # noqa: PLC0415  (list_ports: only when an open failed)

    found = [p.device + (f" ({p.description})" if p.description not in ("", "n/a") else "") for p in serial_ports()]
    listed = f"the serial ports here: {', '.join(found)}" if found else "this machine lists no serial port"
    return f"{listed} (or sim:// for the simulated board)"


def holder_line(path: str) -> str:
    """Who holds a port open, as far as /proc tells (Linux; processes of other users are not visible)."""
    holders = port_holders(path)
    if not holders:
        return "another program holds it open (exclusively); close it first"
    named = ", ".join(f"pid {pid} ({command})" for pid, command in holders)
    return f"it is in use by {named}; stop that first"


def port_holders(path: str) -> list[tuple[int, str]]:
    """(pid, command line) of each process holding an flock on path, from /proc/locks (Linux); [] where it
    cannot tell. The lock, not an open descriptor: the simulator keeps its pty's far end open too."""
    try:
        st = os.stat(path)
        locks = Path("/proc/locks").read_text().splitlines()
    except OSError:
        return []
    device = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    found = []
    for line in locks:
        fields = line.split()  # "1: FLOCK  ADVISORY  WRITE 1234 00:05:6 0 EOF"
        if len(fields) < 6 or fields[1] != "FLOCK" or fields[5] != device:
            continue
        pid = int(fields[4])
        try:
            command = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            command = "?"
        found.append((pid, command.strip() or "?"))
    return sorted(set(found))


def _hint(url: str, exc: BaseException) -> str:
    """What to do about an error the user can fix (pyserial keeps the OS errno on its exception)."""
    if getattr(exc, "errno", None) == errno.EACCES:
        return (
            f"; your user may not use it: add yourself to its group (`ls -l {url}` shows it, usually dialout: "
            "`sudo usermod -aG dialout $USER`, then log in again; docs/firmware.md has a udev rule)"
        )
    return ""
