"""The push's link to its board, and the way back after a push failed.

PushLink holds the session and opens the port again when the link is gone (a board that reset, a USB port
that re-enumerated). restore and put_back put the board back on the values it had before the push, read
back, and say what it runs (and what its flash holds) for the failure's message.
"""

from __future__ import annotations

import time

from hilstation.device import DeviceError, DeviceSession
from hilstation.device.params import BoardValues, read_values
from hilstation.device.push import abort, apply_changes, save
from hilstation.device.session import StreamSink
from hilstation.errors import InternalError
from hilstation.protocol import PARAMS_BY_ID
from hilstation.push.plan import mismatches, plan_changes
from hilstation.transport import PortError

RECONNECT_TIMEOUT_S = 10.0
NOT_SAVED = "; its flash was not written (no SAVE was sent)"


class PushLink:
    """The session of one push on a port, opened again when its link is gone; on_stream sees every item
    streamed, on the session's reader thread."""

    def __init__(self, port: str, on_stream: StreamSink) -> None:
        self.port = port
        self._on_stream = on_stream
        self._session: DeviceSession | None = None
        self._uid: bytes | None = None  # the board the push began on: the only one it may write to

    @property
    def session(self) -> DeviceSession:
        if self._session is None:
            raise InternalError(f"the push has no session on {self.port} before it connects")
        return self._session

    @property
    def alive(self) -> bool:
        return self._session is not None and self._session.alive

    def open(self) -> DeviceSession:
        self._session = DeviceSession(self.port, on_stream=self._on_stream)
        if self._uid is None:
            self._uid = self._session.info.device_uid
        return self._session

    def close(self) -> None:
        if self._session is not None:
            self._session.close()

    def reconnect(self) -> DeviceSession:
        """A new session on the same port (the old one's link is gone), waiting for the board to come back."""
        self.close()
        deadline = time.monotonic() + RECONNECT_TIMEOUT_S
        while True:
            try:
                session = self.open()
            except (DeviceError, PortError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.3)
                continue
            if self._uid is None or session.info.device_uid == self._uid:
                return session
            # another board has the name now (a hub that re-enumerated, a port number reused): the way back
            # must not write the old board's parameters into it
            other = session.info.device_uid.hex()
            session.close()
            self._session = None
            if time.monotonic() > deadline:
                raise DeviceError(
                    f"{self.port}: another board ({other}) answered after the link was lost, not the one pushed "
                    f"({self._uid.hex()}); it was left untouched"
                )
            time.sleep(0.3)


def restore(link: PushLink, before: BoardValues, txn_id: int, why: str, *, flash_note: str = NOT_SAVED) -> str:
    """Put the board back on the values it had before the push; returns what happened, for the message.

    Tries the open session first; if it fails (a link that died without the reader noticing yet),
    reconnects and tries once more."""
    last: Exception | None = None
    for attempt in range(2):
        try:
            usable = attempt == 0 and link.alive
            session = link.session if usable else link.reconnect()
            return _restore_on(session, before, txn_id, why, reconnected=not usable) + flash_note
        except (DeviceError, PortError) as exc:
            last = exc
    return (
        f"{why}; the previous parameters could not be confirmed ({last}): "
        f"run `hilstation push --port {link.port} --rollback` when the board is back"
    )


def put_back(link: PushLink, before: BoardValues, txn_id: int, why: str) -> str:
    """After a failure from SAVE on: the board's parameters back to what they were (restore), then its flash
    too, read back: a SAVE whose answer was lost may have written the new set. Flash is put back when it
    held the board's values before the push (nothing was unsaved then); the message says what the board
    runs and what its flash holds, as read back."""
    line = restore(link, before, txn_id, why, flash_note="")
    try:
        session = link.session if link.alive else link.reconnect()
        now = read_values(session)
        if mismatches(before.bits, now.bits):
            return line  # the parameters are not back: restore's message says so and what to do
        if not now.unsaved:
            return f"{line}, and its flash holds them (read back)"
        if before.unsaved:
            return f"{line}; its flash differs from them ({param_names(now.unsaved)}), as it did before the push"
        save(session)
        again = read_values(session)
    except (DeviceError, PortError) as exc:
        return f"{line}; what its flash holds could not be read ({exc}): run `hilstation probe --port {link.port}`"
    if again.unsaved:
        return f"{line}; its flash still differs from them ({param_names(again.unsaved)}): run --rollback --save"
    return f"{line}; its flash had been written with the new set and was saved back to them (read back)"


def _restore_on(session: DeviceSession, before: BoardValues, txn_id: int, why: str, *, reconnected: bool) -> str:
    abort(session, txn_id)  # what the failed push staged, if the board still holds it
    now = read_values(session)
    where = "after reconnecting: " if reconnected else ""
    writable = {pid: b for pid, b in before.bits.items() if not PARAMS_BY_ID[pid].read_only}
    back = plan_changes(now.bits, writable)
    if not back:
        return f"{why}; {where}the board runs its previous parameters (all {len(now.bits)} read back)"
    apply_changes(session, back, lambda _line: None)
    again = read_values(session)
    bad = mismatches(before.bits, again.bits)
    if bad:
        return f"{why}; restoring the previous parameters left {'; '.join(bad)}: run --rollback"
    return f"{why}; {where}the previous parameters were restored (all {len(again.bits)} read back)"


def param_names(ids: tuple[int, ...]) -> str:
    """The parameters' names, comma-separated, in the order given."""
    return ", ".join(PARAMS_BY_ID[pid].name for pid in ids)
