"""A port the user may not open says what to do about it, in one line."""

from __future__ import annotations

import errno

import pytest
import serial

from hilstation.transport import PortError, open_port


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
