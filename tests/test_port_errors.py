"""A port the user may not open says what to do about it, in one line."""

from __future__ import annotations

import errno
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import serial

from hilstation.transport import PortError, open_port, port_holders
from tests.conftest import SimProcess, hilstation, poll_until

HILSTATION = [sys.executable, "-m", "hilstation"]


def _refuse(code: int) -> object:
    def serial_for_url(url: str, **_: object) -> None:
        raise serial.SerialException(code, f"could not open port {url}: [Errno {code}] {errno.errorcode[code]}")

    return serial_for_url


def test_permission_denied_names_the_group_to_join(monkeypatch: pytest.MonkeyPatch) -> None:
    # running as root, the OS would let us open anything: pyserial's refusal is made here instead
    monkeypatch.setattr(serial, "serial_for_url", _refuse(errno.EACCES))
    with pytest.raises(PortError) as e:
        open_port("/dev/ttyACM0")
    text = str(e.value)
    assert "\n" not in text and text.startswith("cannot open /dev/ttyACM0")
    assert "sudo usermod -aG dialout $USER" in text and "docs/firmware.md" in text


@pytest.mark.parametrize("code", [errno.ENOENT, errno.EBUSY, errno.EIO])
def test_other_errors_get_no_permission_hint(monkeypatch: pytest.MonkeyPatch, code: int) -> None:
    monkeypatch.setattr(serial, "serial_for_url", _refuse(code))
    with pytest.raises(PortError) as e:
        open_port("/dev/ttyACM0")
    assert "dialout" not in str(e.value)


def test_a_port_is_one_programs_and_the_second_is_told_who_has_it(
    sim_factory: type[SimProcess], tmp_path: Path
) -> None:
    # two captures on one board split its stream and both said "complete" (issue 14): the second is refused
    link = tmp_path / "imu0"
    sim_factory("--flash", "none", "--link", str(link)).next_path()
    first = subprocess.Popen(
        [*HILSTATION, "capture", "--port", str(link), "--duration", "60s", "--out", str(tmp_path / "a.mcap")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        poll_until(lambda: port_holders(str(link)) or None, 30, "the first capture to hold the port")
        second = hilstation("capture", "--port", str(link), "--duration", "5s", "--out", str(tmp_path / "b.mcap"))
        assert second.returncode == 3, second.stderr
        assert second.stderr.count("\n") == 1, second.stderr
        assert f"it is in use by pid {first.pid} (" in second.stderr and "capture --port" in second.stderr
        assert not (tmp_path / "b.mcap").exists()
    finally:
        first.send_signal(signal.SIGINT)
        first.communicate(timeout=60)
    # once the first has let go, the port opens again
    port = open_port(str(link))
    port.close()
