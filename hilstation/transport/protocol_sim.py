"""pyserial URL handler for sim://: a simulated board behind the ordinary Serial API.

    serial.serial_for_url("sim://bench1?profile=paper&seed=1&speed=max")

After hilstation.transport.register_sim() (open_port does it), any code that opens a port works
unchanged against the simulator. Options: see hilstation.sim.options. At speed=max, read(n) returns what
one step of simulated time produced (up to about one second of samples) rather than waiting for all n
bytes: there is no wall-clock timeout to wait for in simulated time. The board behaves like an mbed on
USB: during a link outage every call raises SerialException (as an unplugged /dev/ttyACM0 does) and
opening fails until the board is back.
"""

from __future__ import annotations

import time

from serial.serialutil import PortNotOpenError, SerialBase, SerialException, Timeout

from hilstation.errors import UsageError
from hilstation.sim import plugged
from hilstation.sim.device import SimDevice
from hilstation.sim.options import parse_sim_url

_POLL_S = 0.002  # longest sleep while waiting in real time (keeps latency near a USB frame's)


class Serial(SerialBase):
    """A port onto a simulated board."""

    _device: SimDevice | None = None
    is_open: bool

    def open(self) -> None:
        if self._port is None:
            raise SerialException("Port must be configured before it can be used.")
        if self.is_open:
            raise SerialException("Port is already open.")
        try:
            options = parse_sim_url(self.portstr)
        except UsageError as exc:
            raise SerialException(str(exc)) from exc
        device = plugged.board(options, self.portstr)
        if device.is_down():
            device.skip_outage()  # at speed=max the outage passes while the host waits to retry
            raise SerialException(f"could not open port {self.portstr}: the board is disconnected")
        device.discard_host_buffer()
        self._device = device
        self.is_open = True

    def close(self) -> None:
        self.is_open = False
        self._device = None

    def _reconfigure_port(self, force_update: bool = False) -> None:
        pass  # baud rate and framing do not change a simulated link (its rate is the baud= option)

    def _live(self) -> SimDevice:
        if not self.is_open or self._device is None:
            raise PortNotOpenError()
        if self._device.is_down():
            raise SerialException(
                "device reports readiness to read but returned no data "
                "(device disconnected or multiple access on port?)"
            )
        return self._device

    @property
    def in_waiting(self) -> int:
        device = self._live()
        with device.lock:
            device.sync()
            return len(device.link.host_buffer)

    def read(self, size: int = 1) -> bytes:
        device = self._live()
        out = bytearray()
        timeout = Timeout(self._timeout)
        while len(out) < size:
            out += device.read_now(size - len(out))
            if len(out) >= size or timeout.expired():
                break
            if not device.options.realtime:
                if out:
                    break  # simulated time has no timeout to wait for: what one step produced is what there is
                if not device.firmware.streams:
                    time.sleep(min(0.005, max(0.0, timeout.time_left()) if self._timeout is not None else 0.005))
                continue
            if device.is_down():
                if out:
                    break
                self._live()  # raises
            wait = device.seconds_until_next_event()
            if self._timeout is not None:
                wait = min(wait, timeout.time_left())
            time.sleep(min(max(wait, 0.0), _POLL_S) if device.options.realtime else 0.0)
        return bytes(out)

    def write(self, data: bytes | bytearray | memoryview) -> int:
        device = self._live()
        raw = bytes(data)
        device.write(raw)
        return len(raw)

    def reset_input_buffer(self) -> None:
        self._live().discard_host_buffer()

    def reset_output_buffer(self) -> None:
        self._live()

    def flush(self) -> None:
        self._live()

    @property
    def device(self) -> SimDevice:
        """The simulated board behind this port (for tests and the simulator's own tools)."""
        if self._device is None:
            raise PortNotOpenError()
        return self._device

    # modem lines do not exist on the simulated USB bridge; pyserial expects the calls to work
    def _update_break_state(self) -> None:
        pass

    def _update_rts_state(self) -> None:
        pass

    def _update_dtr_state(self) -> None:
        pass

    @property
    def cts(self) -> bool:
        return True

    @property
    def dsr(self) -> bool:
        return True

    @property
    def ri(self) -> bool:
        return False

    @property
    def cd(self) -> bool:
        return True
