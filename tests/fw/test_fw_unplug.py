"""hs_fw_host --unplug-on TYPE:N:S: the Python simulator's unplug_on fault on the C firmware device.

The N-th request of TYPE is executed, its reply is lost with the link, the pty vanishes for S s and a new
one appears behind the same --link path; the device runs on (no reboot, parameters kept).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from hilstation.device import DeviceError, DeviceSession, DeviceTimeoutError, LinkLostError
from hilstation.protocol import PARAMS_BY_NAME, from_bits, to_bits
from hilstation.protocol.layout import Direction
from hilstation.protocol.messages import (
    MESSAGE_CLASSES,
    MsgType,
    ParamGet,
    ParamSet,
    ParamSetResult,
    ParamValue,
    ResultCode,
    Status,
    StatusRequest,
)
from hilstation.transport import PortError
from tests.fw.device import HANDSHAKE_S, STOP_S, read_pty_line, start_fw_host, stop_fw_host

OUTAGE_S = 1.5
# bounds a hang (the link never back), generous: a loaded machine starts the new pty late. That the device ran
# on through the outage is told by its own uptime, below, not by the wall clock
RECONNECT_S = 60.0
CF_B = PARAMS_BY_NAME["cf_b"]


def _get_cf_b(s: DeviceSession) -> float:
    reply = s.request(ParamGet(param_id=CF_B.id))
    assert isinstance(reply, ParamValue) and reply.result == ResultCode.OK
    return float(from_bits(CF_B.type, reply.value_bits))


def _set_cf_b(s: DeviceSession, value: float) -> None:
    reply = s.request(ParamSet(param_id=CF_B.id, param_type=CF_B.type, value_bits=to_bits(CF_B.type, value)))
    assert isinstance(reply, ParamSetResult) and reply.result == ResultCode.OK


def _uptime_ms(s: DeviceSession) -> int:
    reply = s.request(StatusRequest())
    assert isinstance(reply, Status)
    return reply.uptime_ms


def _reconnect(link: Path, timeout_s: float) -> DeviceSession:
    """A new session on link, retried while the port is gone (dangling link) or not answering."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return DeviceSession(str(link), handshake_timeout_s=1.0)
        except (PortError, DeviceError) as exc:
            if time.monotonic() >= deadline:
                pytest.fail(f"no session on {link} within {timeout_s:g} s after the outage: {exc}")
            time.sleep(0.05)


def _stop(proc: subprocess.Popen[bytes]) -> tuple[int, str]:
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=STOP_S)
    return proc.returncode, err.decode(errors="replace")


def test_unplug_on_drops_the_link_and_the_device_runs_on(fw_host_binary: Path, tmp_path: Path) -> None:
    link = tmp_path / "board"
    _, proc = start_fw_host(fw_host_binary, link=link, unplug_on=f"PARAM_GET:2:{OUTAGE_S}")
    try:
        with DeviceSession(str(link), handshake_timeout_s=HANDSHAKE_S) as s:
            _set_cf_b(s, 0.97)  # volatile state the outage must not lose
            assert _get_cf_b(s) == pytest.approx(0.97)  # PARAM_GET 1
            before_ms = _uptime_ms(s)
            with pytest.raises((LinkLostError, DeviceTimeoutError)):
                _get_cf_b(s)  # PARAM_GET 2: executed, its reply lost with the link
            lost_at = time.monotonic()
        new_pty = read_pty_line(proc, RECONNECT_S)  # printed when the link is back
        assert os.readlink(link) == new_pty
        with _reconnect(link, RECONNECT_S - (time.monotonic() - lost_at)) as s:
            assert time.monotonic() - lost_at < RECONNECT_S
            assert _get_cf_b(s) == pytest.approx(0.97)  # no reboot: the RAM value is still active
            after_ms = _uptime_ms(s)
            assert s.info.board_name == "hs_fw_host"
        assert after_ms > OUTAGE_S * 1000
        assert after_ms - before_ms >= OUTAGE_S * 1000  # the device ran on through the outage
        # fires once: more PARAM_GETs on the new link are answered
        with DeviceSession(str(link), handshake_timeout_s=HANDSHAKE_S) as s:
            for _ in range(3):
                assert _get_cf_b(s) == pytest.approx(0.97)
        status, err = _stop(proc)
    finally:
        stop_fw_host(proc)
    assert status == 0, err
    assert f"link down for {OUTAGE_S:g} s" in err
    assert f"link up on {new_pty}" in err
    assert not os.path.lexists(link)  # removed at exit: it pointed to this device's current pty


def _run(binary: Path, value: str) -> subprocess.CompletedProcess[str]:
    # --help after the option: a valid value is parsed, then usage is printed (exit 0)
    return subprocess.run(
        [str(binary), "--unplug-on", value, "--help"], capture_output=True, text=True, timeout=30, check=False
    )


def test_unplug_on_knows_every_request_type(fw_host_binary: Path) -> None:
    binary = fw_host_binary / "hs_fw_host"
    requests = [t.name for t in MsgType if MESSAGE_CLASSES[t].DIRECTION is Direction.HOST]
    assert "PARAM_SET" in requests and "HELLO" in requests
    for name in requests:
        proc = _run(binary, f"{name}:3:2")
        assert proc.returncode == 0, (name, proc.stderr)
    assert _run(binary, "param_set:1:0.5").returncode == 0  # as the simulator, any case


@pytest.mark.parametrize(
    ("value", "why"),
    [
        ("NO_SUCH:1:1", "unknown message type NO_SUCH"),
        ("SAMPLE:1:1", "SAMPLE is sent by the device"),
        ("PARAM_SET:0:1", "wants TYPE:N:S"),
        ("PARAM_SET:1:0", "wants TYPE:N:S"),
        ("PARAM_SET:1", "wants TYPE:N:S"),
        ("PARAM_SET:x:1", "wants TYPE:N:S"),
        ("PARAM_SET:1:2:3", "wants TYPE:N:S"),
    ],
)
def test_unplug_on_rejects_a_bad_value(fw_host_binary: Path, value: str, why: str) -> None:
    proc = _run(fw_host_binary / "hs_fw_host", value)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and why in proc.stderr, proc.stderr
