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
from hilstation.transport.usb import serial_ports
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


@pytest.mark.parametrize(
    "command",
    [
        ["probe"],
        ["capture", "--duration", "1s", "--out", "{tmp}/run.mcap"],
        ["protocol", "conform"],
        ["push", "tests/loop/golden/tuned-record.json"],
        ["verify", "--duration", "1s"],
    ],
)
def test_a_port_that_does_not_exist_is_said_once_with_the_ports_that_do(tmp_path: Path, command: list[str]) -> None:
    # issue 31, 20: "cannot open P: [Errno 2] could not open port P: [Errno 2] No such file or directory: 'P'"
    missing = str(tmp_path / "ttyUSB9")
    args = [a.replace("{tmp}", str(tmp_path)) for a in command]
    proc = hilstation(*args, "--port", missing, cwd=Path(__file__).resolve().parents[1], timeout=120)
    assert proc.returncode == 3, proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.count(missing) == 1 and "Errno" not in proc.stderr, proc.stderr
    assert f"cannot open {missing}: no such port; " in proc.stderr
    listed = [p.device for p in serial_ports()]
    if listed:
        assert "the serial ports here: " in proc.stderr and all(p in proc.stderr for p in listed)
    else:
        assert "this machine lists no serial port" in proc.stderr
    assert "(or sim:// for the simulated board)" in proc.stderr
    assert not (tmp_path / "run.mcap").exists()
