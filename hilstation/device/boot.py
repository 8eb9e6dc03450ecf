"""Telling a board's new boot from its old one (PROTOCOL.md 6.4), after a REBOOT or a reset.

A 1.1 board names each boot in DEVICE_INFO.boot_id: a different id is a new boot, the same id the old one,
whatever the timing. A 1.0 board (boot_id 0) gives only circumstantial evidence: its frame counter starts
at 0 at boot, and its uptime goes back.
"""

from __future__ import annotations

from dataclasses import dataclass

from hilstation.protocol.messages import DeviceInfo

_WRAP_MARGIN = 256  # frames: an old run near the top of the u16 counter that wraps is not a restart


@dataclass(frozen=True, slots=True)
class BootMark:
    """What identifies one run of a board: boot_id (0: a 1.0 board), its uptime in ms and the frame seq of a
    reply of that run (None: not known)."""

    boot_id: int
    uptime_ms: int
    reply_seq: int | None

    @staticmethod
    def of(info: DeviceInfo, reply_seq: int | None, uptime_ms: int | None = None) -> BootMark:
        """The mark of the run that sent info; uptime_ms overrides info's (a 1.0 board sends none)."""
        return BootMark(info.boot_id, info.uptime_ms if uptime_ms is None else uptime_ms, reply_seq)


def seq_restarted(before_seq: int | None, now_seq: int | None) -> bool:
    """The board's frame counter went back: a new run answers (PROTOCOL.md 1.1: it starts at 0 at boot)."""
    if before_seq is None or now_seq is None:
        return False
    wrapped = before_seq > 0xFFFF - _WRAP_MARGIN and now_seq < _WRAP_MARGIN
    return now_seq < before_seq and not wrapped


def is_new_boot(before: BootMark, now: BootMark) -> bool:
    """True when `now` comes from a later boot than `before`.

    With boot ids on both sides only they decide. Without (a 1.0 board), the uptime going back or the frame
    counter restarting: neither alone is certain (a board up for less time than a reboot takes never looks
    rebooted by its uptime), which is why 1.1 added the id."""
    if before.boot_id and now.boot_id:
        return now.boot_id != before.boot_id
    return now.uptime_ms < before.uptime_ms or seq_restarted(before.reply_seq, now.reply_seq)
