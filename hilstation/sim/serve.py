"""Serve a simulated board on a pseudo-terminal (or a loopback TCP port), as a USB serial port would.

Other programs open the printed path like /dev/ttyACM0. A link outage closes the pty (readers get an
I/O error, as when a USB cable is pulled) and opens a new one when it ends; --link keeps a stable
symlink to whichever pty is current, the way udev names keep a board's path.
"""

from __future__ import annotations

import array
import contextlib
import errno
import fcntl
import ipaddress
import os
import select
import socket
import termios
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hilstation.errors import UsageError
from hilstation.sim.device import SimDevice

_IDLE_S = 0.01  # longest wait between looks at the clock
# Shortest wait while the UART drains: the board's USB bridge hands the host what the UART brought in a few
# milliseconds late, in packets, not byte by byte (an FTDI bridge's latency timer is 16 ms by default; DAPLink
# sends once per 1 ms USB frame at best). Woken at each byte's time (87 us at 115200 baud), the loop ran the
# firmware one sample at a time and took a fifth of a core at real time, half a core at 10x.
_BRIDGE_LATENCY_S = 0.004
_RECENT_BYTES = 1 << 17  # more than a pty buffers


class Endpoint:
    """The host-facing end of a port: a file descriptor to read host bytes from and write device bytes to."""

    path: str
    # Whether a host has the port open. A pty cannot tell, so it counts as open from the host's first byte
    # (every session starts by writing); until then the board's bytes are lost, as an mbed's USB bridge
    # loses what the target sends while no host holds the port.
    host_present: bool = False

    def fileno(self) -> int:
        raise NotImplementedError

    def recv(self) -> bytes | None:
        """Bytes from the host; b'' if none now; None if the host side is gone."""
        raise NotImplementedError

    def unread(self) -> int:
        """Bytes sent that the host has not read yet (lost if the port goes away now)."""
        return 0

    def take_unread(self) -> int:
        """Take back every byte sent that the host has not read, and say how many: after this the host can
        read none of them, so they are exactly what it lost."""
        return self.unread()

    def send(self, data: bytes) -> int:
        """Bytes accepted (0 when the host's buffer is full)."""
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError


class PtyEndpoint(Endpoint):
    """A pseudo-terminal in raw mode; this side keeps the slave open so the pty lives between host opens."""

    def __init__(self, link: Path | None) -> None:
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.path = os.ttyname(self._slave)
        self.link = link
        if link is not None:
            tmp = link.with_name(link.name + ".tmp")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(self.path)
            tmp.replace(link)  # atomic: a reader never sees the name missing

    def fileno(self) -> int:
        return self._master

    def unread(self) -> int:
        buf = array.array("i", [0])
        try:
            fcntl.ioctl(self._slave, termios.FIONREAD, buf)
        except OSError:
            return 0
        return int(buf[0])

    def take_unread(self) -> int:
        # FIONREAD sees only the line discipline's 4 KiB; the pty's flip buffers behind it hold more, and
        # they move up as room is made. Reading the slave ourselves until it stays empty takes them all.
        taken, idle = 0, 0
        os.set_blocking(self._slave, False)
        while idle < 3:
            try:
                chunk = os.read(self._slave, 65536)
            except (BlockingIOError, OSError):
                chunk = b""
            if chunk:
                taken, idle = taken + len(chunk), 0
            else:
                idle += 1
                time.sleep(0.01)  # let the kernel push the flip buffers into the line discipline
        return taken

    def recv(self) -> bytes | None:
        try:
            data = os.read(self._master, 4096)
            self.host_present = self.host_present or bool(data)
            return data
        except BlockingIOError:
            return b""
        except OSError as exc:
            if exc.errno == errno.EIO:
                return b""
            raise

    def send(self, data: bytes) -> int:
        try:
            return os.write(self._master, data)
        except BlockingIOError:
            return 0
        except OSError as exc:
            if exc.errno == errno.EIO:
                return 0
            raise

    def close(self) -> None:
        # The name goes with the device node, as udev removes /dev/serial/by-id names: a host reopening it
        # during an outage must find no port, not a pty number the kernel has since given to another device.
        # Only our own link: another board may have taken the name meanwhile.
        if self.link is not None:
            with contextlib.suppress(OSError):
                if os.readlink(self.link) == self.path:
                    self.link.unlink()
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)


class TcpEndpoint(Endpoint):
    """A loopback TCP listener taking one host connection at a time (pyserial's socket://HOST:PORT)."""

    def __init__(self, host: str, port: int) -> None:
        if not ipaddress.ip_address(host).is_loopback:
            raise UsageError(f"the simulator listens on loopback only; {host} is not a loopback address")
        self._server = socket.create_server((host, port), reuse_port=False)
        self._server.setblocking(False)
        self.port = self._server.getsockname()[1]
        self.path = f"socket://{host}:{self.port}"
        self._client: socket.socket | None = None

    def fileno(self) -> int:
        return self._client.fileno() if self._client is not None else self._server.fileno()

    def _accept(self) -> None:
        if self._client is None:
            try:
                self._client, _ = self._server.accept()
                self.host_present = True
                self._client.setblocking(False)
                self._client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            except BlockingIOError:
                pass

    def recv(self) -> bytes | None:
        self._accept()
        if self._client is None:
            return b""
        try:
            data = self._client.recv(4096)
        except BlockingIOError:
            return b""
        except OSError:
            data = b""
        if not data:
            self._client.close()
            self._client = None
            self.host_present = False
            return None
        return data

    def send(self, data: bytes) -> int:
        self._accept()
        if self._client is None:
            return len(data)  # nobody connected: the bytes fall on the floor, like an unopened port
        try:
            return self._client.send(data)
        except BlockingIOError:
            return 0
        except OSError:
            self._client.close()
            self._client = None
            self.host_present = False
            return len(data)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
        self._server.close()


@dataclass
class ServeResult:
    endpoints_opened: int
    seconds: float


def serve(
    device: SimDevice,
    make_endpoint: Callable[[], Endpoint],
    *,
    on_endpoint: Callable[[Endpoint], None],
    duration_s: float | None = None,
    should_stop: Callable[[], bool] = lambda: False,
) -> ServeResult:
    """Run the board until duration_s of wall time has passed or should_stop() is true."""
    start = time.monotonic()
    endpoint = make_endpoint()
    opened = 1
    on_endpoint(endpoint)
    pending = b""
    recent = bytearray()  # the last bytes handed to the endpoint, to know what an unplug destroyed
    lost = bytearray()  # bytes sent while no host held the port
    realtime = device.options.realtime
    try:
        while not should_stop() and (duration_s is None or time.monotonic() - start < duration_s):
            if device.is_down():
                _forget_unread(device, endpoint, recent, pending)
                endpoint.close()  # the USB cable is out: the device node goes away
                pending = b""
                recent.clear()
                _wait_out_outage(device, should_stop)
                endpoint = make_endpoint()
                opened += 1
                on_endpoint(endpoint)
                continue
            fd = endpoint.fileno()
            want_write = bool(pending) or not realtime
            timeout = min(_IDLE_S, max(_BRIDGE_LATENCY_S, device.seconds_until_next_event())) if realtime else 0.05
            readable, writable, _ = select.select([fd], [fd] if want_write else [], [], timeout)
            if readable:
                data = endpoint.recv()
                if data:
                    device.write(data)
            if not endpoint.host_present:
                if realtime:  # time goes on; what the board sends meanwhile is lost
                    lost += device.read_now(4096)
                    cut = lost.rfind(b"\x00") + 1
                    if cut:
                        with device.lock:
                            device.link.undeliver(bytes(lost[:cut]))
                        del lost[:cut]
                continue
            lost.clear()
            if pending:
                sent = endpoint.send(pending)
                recent += pending[:sent]
                pending = pending[sent:]
            if not pending and (realtime or writable):
                pending = device.read_now(4096)
                if pending:
                    sent = endpoint.send(pending)
                    recent += pending[:sent]
                    pending = pending[sent:]
            if len(recent) > _RECENT_BYTES:
                del recent[: len(recent) - _RECENT_BYTES]
    finally:
        endpoint.close()
    return ServeResult(opened, time.monotonic() - start)


def _forget_unread(device: SimDevice, endpoint: Endpoint, recent: bytearray, pending: bytes) -> None:
    """Take what the host will never read off the simulator's ground truth.

    The link is down, so nothing new goes in; the host gets half a second to read what the pty holds
    (the in-flight loss of an unplug is the link's, already counted). Whatever is still unread then is
    taken back from the port (a busy host may be far behind, and more than FIONREAD tells is buffered),
    and it, plus what was never written, is lost with the device node.
    """
    deadline = time.monotonic() + 0.5
    while endpoint.unread() and time.monotonic() < deadline:
        time.sleep(0.005)
    unread = min(endpoint.take_unread(), len(recent))
    if not unread and not pending:
        return
    start = recent.rfind(b"\x00", 0, len(recent) - unread)  # back to the delimiter before a split frame
    with device.lock:
        device.link.undeliver(bytes(recent[start + 1 :]) + pending)


def _wait_out_outage(device: SimDevice, should_stop: Callable[[], bool]) -> None:
    if not device.options.realtime:
        time.sleep(0.5)  # long enough for a reader to see the port vanish
        device.skip_outage()
        return
    while device.is_down() and not should_stop():
        time.sleep(0.05)
