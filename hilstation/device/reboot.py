"""REBOOT, and waiting until a new run of the board answers (PROTOCOL.md 6.4).

A 1.1 board names its boot in DEVICE_INFO, so a reply of the old boot (a 1.0 board answers for a few ms after
its ACK) is never taken for the new one; a 1.0 board is judged by its frame counter and uptime (device/boot.py).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass

from hilstation.device.boot import BootMark, is_new_boot
from hilstation.device.errors import DeviceError, DeviceTimeoutError, LinkLostError, PushError
from hilstation.device.session import DeviceSession
from hilstation.protocol import Message
from hilstation.protocol.messages import REBOOT_MAGIC, Ack, Reboot, ResultCode, Status, StatusRequest

REBOOT_TIMEOUT_S = 10.0
REBOOT_ACK_S = 1.0  # the ACK to REBOOT, sent once


@dataclass(frozen=True)
class NewRun:
    """The session the new run of the board answered on, and how long after REBOOT it did (s)."""

    session: DeviceSession
    after_s: float


def reboot(session: DeviceSession, reconnect: Callable[[], DeviceSession]) -> NewRun:
    """REBOOT, then handshake until a new boot of the board answers. reconnect: a new session on the same port,
    for a board whose USB re-enumerates at reset. Raises PushError (refused, or no new run within
    REBOOT_TIMEOUT_S; the messages say the values pushed before it are active and saved)."""
    before = _mark(session)
    # Never retried: a retry reaching the new run would reboot it again. An ACK that is late or lost (a busy
    # host, a noisy link, a USB port that re-enumerates at reset) does not mean the board ignored REBOOT: look
    # for a new run either way.
    try:
        ack: Message | None = session.request(Reboot(magic=REBOOT_MAGIC), retries=0, timeout_s=REBOOT_ACK_S)
    except (DeviceTimeoutError, LinkLostError):
        ack = None
    if ack is not None and (not isinstance(ack, Ack) or ack.result != ResultCode.OK):
        raise PushError(f"the board refused REBOOT ({ack!r}); the new values are active and saved")
    if ack is not None:
        before = dataclasses.replace(before, reply_seq=session.last_reply_seq)
    started = time.monotonic()
    deadline = started + REBOOT_TIMEOUT_S
    while True:
        time.sleep(0.05)
        try:
            session.rehandshake(1.0)
            if is_new_boot(before, _mark(session)):
                return NewRun(session, time.monotonic() - started)
        except LinkLostError:
            session = reconnect()  # a board whose USB re-enumerates at reset: open the port again
        except DeviceError:
            pass  # still booting, or answered by the old run
        if time.monotonic() > deadline:
            if ack is None:
                raise PushError(
                    f"the board did not answer REBOOT and did not restart within {REBOOT_TIMEOUT_S:g} s; "
                    "the new values are active and saved"
                )
            raise PushError(f"the board did not come back within {REBOOT_TIMEOUT_S:g} s of REBOOT")


def _uptime_ms(session: DeviceSession) -> int:
    status = session.request(StatusRequest())
    if not isinstance(status, Status):
        raise PushError(f"STATUS_REQUEST answered {type(status).__name__}")
    return status.uptime_ms


def _mark(session: DeviceSession) -> BootMark:
    """The run of the board that answered the session's last handshake (a 1.0 board: its uptime asked for)."""
    info = session.info
    if info.boot_id:
        return BootMark.of(info, session.last_reply_seq)
    seq = session.last_reply_seq
    return BootMark.of(info, seq, uptime_ms=_uptime_ms(session))
