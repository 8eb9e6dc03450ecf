"""`hilstation push`: the parameters of a calibration record onto the board, proven and (optionally) saved.

  hilstation push --port /dev/ttyACM0                      the board's record, calibration/<uid>.json
  hilstation push --port P run-tuned.json --save --reboot   persist, reboot, read back after the reboot
  hilstation push --port P --dry-run                       show the diff, write nothing
  hilstation push --port P --rollback [SNAPSHOT]           restore the values from before the last push

Order: the record is checked against the schema (names, types, ranges) before the port is opened; the
board's current values are read and written as a rollback point; the diff is shown; only what differs is
sent, in one transaction committed with the CRC of the set; every value is read back and compared bit for
bit; the stream is watched until samples carry the new parameter generation. With --save the board writes
its flash (two slots), with --reboot it restarts and is read back again. On any failure the board is left
on (or put back to) its previous parameters and the message says what happened.
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hilstation.device import DeviceError, DeviceSession, LinkLostError, PushError
from hilstation.device.params import BoardValues, GenerationWatch, confirm_generation, read_values
from hilstation.device.push import CommitUnknownError, abort, apply_changes, new_txn_id, save
from hilstation.errors import UsageError
from hilstation.protocol import PARAMS_BY_ID, PARAMS_BY_NAME, from_bits
from hilstation.protocol.messages import REBOOT_MAGIC, Ack, Reboot, ResultCode, Status, StatusRequest
from hilstation.push.plan import (
    Change,
    PlanError,
    diff_table,
    expected_values,
    format_value,
    mismatches,
    plan_changes,
    target_bits,
)
from hilstation.records import default_record_path, read_record
from hilstation.records.snapshots import append_log, latest_snapshot, read_snapshot, write_snapshot
from hilstation.transport import PortError

GENERATION_TIMEOUT_S = 3.0
REBOOT_TIMEOUT_S = 10.0
RECONNECT_TIMEOUT_S = 10.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True, help="serial port, pty path, socket://HOST:PORT or sim://?OPTIONS")
    parser.add_argument("record", nargs="?", type=Path, help="calibration record [calibration/<board uid>.json]")
    parser.add_argument("--save", action="store_true", help="persist to the board's flash after the push")
    parser.add_argument("--reboot", action="store_true", help="with --save: reboot the board and read back again")
    parser.add_argument("--dry-run", action="store_true", help="show the diff against the board and stop")
    parser.add_argument(
        "--rollback",
        nargs="?",
        const="latest",
        metavar="SNAPSHOT",
        help="restore a snapshot (default: the one taken before the last push)",
    )
    parser.add_argument("--root", type=Path, default=Path("calibration"), help="where snapshots live [calibration]")
    parser.add_argument("--any-board", action="store_true", help="allow a record or snapshot of another board")
    parser.set_defaults(run=run)


def _schema_hash(record: Mapping[str, Any], source: Path) -> int | None:
    text = record.get("parameter_schema_hash")
    if text is None:
        return None
    try:
        return int(str(text), 16)
    except ValueError:
        raise PlanError(f"{source}: parameter_schema_hash {text!r} is not a hex number") from None


def _record_target(path: Path) -> tuple[dict[int, int], str | None]:
    record = read_record(path)
    params = record.get("parameters")
    if not isinstance(params, dict):
        raise PlanError(f"{path} has no parameters to push (run calibrate or tune first)")
    return target_bits(params, source=str(path), record_schema_hash=_schema_hash(record, path)), record.get(
        "device_uid"
    )


def _snapshot_target(path: Path) -> tuple[dict[int, int], str]:
    uid, bits, schema = read_snapshot(path)
    values = {
        name: from_bits(PARAMS_BY_NAME[name].type, b) for name, b in bits.items() if not PARAMS_BY_NAME[name].read_only
    }
    return target_bits(values, source=str(path), record_schema_hash=schema), uid


def _board_line(session: DeviceSession, values: BoardValues) -> str:
    info = session.info
    return (
        f"board {info.device_uid.hex()} ({info.board_name}, fw {info.fw_major}.{info.fw_minor}.{info.fw_patch}) "
        f"on {session.port_name}: schema 0x{info.schema_hash:08X} matches, parameter generation {values.generation}"
    )


def _values_line(bits: Mapping[int, int]) -> str:
    return ", ".join(
        f"{PARAMS_BY_ID[pid].name}={format_value(PARAMS_BY_ID[pid], b)}" for pid, b in sorted(bits.items())
    )


class _Push:
    """One push: the session, the values before it, and what to do when it fails."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.watch = GenerationWatch()
        self.session: DeviceSession | None = None
        self.before: BoardValues | None = None
        self.expected: dict[int, int] = {}
        self.log: dict[str, Any] = {"port": args.port}
        self.reboot_s = 0.0
        self.txn_id = new_txn_id()

    def open(self) -> DeviceSession:
        self.session = DeviceSession(self.args.port, on_stream=self.watch)
        return self.session

    def reconnect(self) -> DeviceSession:
        """A new session on the same port (the old one's link is gone), waiting for the board to come back."""
        if self.session is not None:
            self.session.close()
        deadline = time.monotonic() + RECONNECT_TIMEOUT_S
        while True:
            try:
                return self.open()
            except (DeviceError, PortError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.3)

    def restore(self, why: str) -> str:
        """Put the board back on the values it had before the push; returns what happened, for the message.

        Tries the open session first; if it fails (a link that died without the reader noticing yet),
        reconnects and tries once more."""
        assert self.before is not None
        last: Exception | None = None
        for attempt in range(2):
            try:
                usable = attempt == 0 and self.session is not None and self.session.alive
                session = self.session if usable and self.session is not None else self.reconnect()
                return self._restore_on(session, why, reconnected=not usable)
            except (DeviceError, PortError) as exc:
                last = exc
        return (
            f"{why}; the previous parameters could not be confirmed ({last}): "
            f"run `hilstation push --port {self.args.port} --rollback` when the board is back"
        )

    def _restore_on(self, session: DeviceSession, why: str, *, reconnected: bool) -> str:
        assert self.before is not None
        abort(session, self.txn_id)  # what the failed push staged, if the board still holds it
        now = read_values(session)
        where = "after reconnecting: " if reconnected else ""
        back = plan_changes(now.bits, {pid: b for pid, b in self.before.bits.items() if not _ro(pid)})
        if not back:
            return f"{why}; {where}the board runs its previous parameters (all {len(now.bits)} read back)"
        apply_changes(session, back, lambda _line: None)
        again = read_values(session)
        bad = mismatches(self.before.bits, again.bits)
        if bad:
            return f"{why}; restoring the previous parameters left {'; '.join(bad)}: run --rollback"
        return f"{why}; {where}the previous parameters were restored (all {len(again.bits)} read back)"


def _ro(pid: int) -> bool:
    return PARAMS_BY_ID[pid].read_only


def run(args: argparse.Namespace) -> int:
    if args.reboot and not args.save:
        raise UsageError("--reboot without --save would discard the pushed values; add --save")
    if args.rollback is not None and args.record is not None:
        raise UsageError("give a RECORD to push or --rollback [SNAPSHOT], not both")
    target: dict[int, int] | None = None
    target_uid: str | None = None
    source: Path | None = None
    if args.rollback is None and args.record is not None:
        source = args.record
        target, target_uid = _record_target(args.record)  # refused here, before the port is opened
    elif args.rollback not in (None, "latest"):
        source = Path(args.rollback)
        target, target_uid = _snapshot_target(source)
    push = _Push(args)
    with contextlib.ExitStack() as stack:
        session = push.open()
        stack.callback(lambda: push.session.close() if push.session is not None else None)
        uid = session.info.device_uid.hex()
        if target is None:
            source = latest_snapshot(args.root, uid) if args.rollback == "latest" else default_record_path(uid)
            target, target_uid = _snapshot_target(source) if args.rollback else _record_target(source)
        if target_uid and target_uid != uid and not args.any_board:
            raise UsageError(f"{source} is for board {target_uid}, this is board {uid} (--any-board to push anyway)")
        before = push.before = read_values(session)
        print(_board_line(session, before))
        changes = plan_changes(before.bits, target)
        push.expected = expected_values(before.bits, changes)
        print(f"{'rollback to' if args.rollback else 'push'} {source}: {len(changes)} of {len(target)} differ")
        for line in diff_table(changes):
            print(line)
        if args.dry_run:
            print("dry run: nothing was written")
            return 0
        snapshot: Path | None = None
        if changes:  # a push that changes nothing leaves no rollback point (rolling back to it would do nothing)
            snapshot = write_snapshot(
                args.root,
                uid,
                before.bits,
                generation=before.generation,
                port=args.port,
                kind="before-rollback" if args.rollback else "before-push",
            )
            print(f"rollback point: {snapshot} (generation {before.generation}): {_values_line(before.bits)}")
        push.log.update(
            {
                "source": str(source),
                "snapshot": None if snapshot is None else str(snapshot),
                "changes": _log_changes(changes),
                "rollback": bool(args.rollback),
            }
        )
        try:
            _apply(push, changes)
            if args.save:
                _save(push)
        except (PushError, DeviceError) as exc:
            push.log["outcome"] = f"failed: {exc}"
            append_log(args.root, uid, push.log)
            if isinstance(exc, PushError):
                raise
            raise PushError(str(exc)) from exc
        push.log["outcome"] = "ok"
        log_path = append_log(args.root, uid, push.log)
        print(f"logged to {log_path}")
    return 0


def _log_changes(changes: tuple[Change, ...]) -> list[dict[str, Any]]:
    return [{"name": c.spec.name, "old": c.old, "new": c.new, "new_bits": f"0x{c.new_bits:08X}"} for c in changes]


def _apply(push: _Push, changes: tuple[Change, ...]) -> None:
    session = push.session
    assert session is not None and push.before is not None
    if changes:
        try:
            applied = apply_changes(session, changes, print, txn_id=push.txn_id)
        except CommitUnknownError as exc:
            raise PushError(push.restore(str(exc))) from exc
        except PushError as exc:
            if isinstance(exc.__cause__, DeviceError):  # the link or the board stopped answering: check it
                raise PushError(push.restore(str(exc))) from exc
            raise
        generation = applied.generation
        print(
            f"committed {applied.applied} parameters in one step: generation {push.before.generation} -> {generation}"
        )
    else:
        generation = push.before.generation
    try:
        after = read_values(session)
    except DeviceError as exc:
        raise PushError(push.restore(f"reading back failed ({exc})")) from exc
    bad = mismatches(push.expected, after.bits)
    if bad:
        raise PushError(push.restore(f"read-back differs: {'; '.join(bad)}"))
    print(f"read back bit for bit: all {len(after.bits)} parameters as expected")
    if changes:
        try:
            seen = confirm_generation(session, push.watch, generation, GENERATION_TIMEOUT_S)
        except DeviceError as exc:
            raise PushError(push.restore(f"watching the stream failed ({exc})")) from exc
        if not seen:
            raise PushError(
                push.restore(f"no sample carried generation {generation} within {GENERATION_TIMEOUT_S:g} s")
            )
        print(f"samples carry generation {generation}: the board computes with the new parameters")


def _uptime_ms(session: DeviceSession) -> int:
    status = session.request(StatusRequest())
    if not isinstance(status, Status):
        raise PushError(f"STATUS_REQUEST answered {type(status).__name__}")
    return status.uptime_ms


def _seq_restarted(ack_seq: int, now_seq: int | None) -> bool:
    """The board's frame counter went back since its REBOOT ACK: a new run answers (PROTOCOL.md 1.1: it starts
    at 0 at boot). An old run near the top of the u16 counter wraps to small values: that is not a restart."""
    if now_seq is None:
        return False
    wrapped = ack_seq > 0xFFFF - 256 and now_seq < 256
    return now_seq < ack_seq and not wrapped


def _reboot(push: _Push, session: DeviceSession) -> DeviceSession:
    """REBOOT, then handshake until a new run of the board answers (a HELLO sent in the few ms between the ACK
    and the reset would be answered by the old run): its frame counter restarted, or its uptime is below the
    uptime before REBOOT. The uptime alone is not enough: a board up for less time than a reboot takes would
    never look rebooted."""
    before_ms = _uptime_ms(session)
    ack = session.request(Reboot(magic=REBOOT_MAGIC), retries=0)
    if not isinstance(ack, Ack) or ack.result != ResultCode.OK:
        raise PushError(f"the board refused REBOOT ({ack!r}); the new values are active and saved")
    ack_seq = session.last_reply_seq or 0
    started = time.monotonic()
    deadline = started + REBOOT_TIMEOUT_S
    while True:
        time.sleep(0.05)
        try:
            session.rehandshake(1.0)
            restarted = _seq_restarted(ack_seq, session.last_reply_seq)
            if _uptime_ms(session) < before_ms or restarted:
                push.reboot_s = time.monotonic() - started
                return session
        except LinkLostError:
            session = push.reconnect()  # a board whose USB re-enumerates at reset: open the port again
        except DeviceError:
            pass  # still booting, or answered by the old run
        if time.monotonic() > deadline:
            raise PushError(f"the board did not come back within {REBOOT_TIMEOUT_S:g} s of REBOOT")


def _save(push: _Push) -> None:
    session = push.session
    assert session is not None
    try:
        result = save(session)
    except PushError as exc:
        raise PushError(push.restore(str(exc))) from exc
    after = read_values(session)
    if after.unsaved:
        names = ", ".join(PARAMS_BY_ID[pid].name for pid in after.unsaved)
        raise PushError(push.restore(f"after SAVE the board still reports unsaved values: {names}"))
    print(
        f"saved to flash slot {'AB'[result.slot] if result.slot < 2 else result.slot} (save #{result.save_counter}, "
        f"image CRC 0x{result.image_crc:08X}); nothing differs from flash"
    )
    if not push.args.reboot:
        return
    session = _reboot(push, session)
    rebooted = read_values(session)
    took = push.reboot_s
    bad = mismatches(push.expected, rebooted.bits)
    if bad:
        raise PushError(f"after the reboot the board runs different values: {'; '.join(bad)} (the save did not hold)")
    if rebooted.unsaved:
        raise PushError("after the reboot the board reports values that differ from its flash")
    print(
        f"rebooted: the board answered again after {took:.1f} s; read back after reboot: all "
        f"{len(rebooted.bits)} parameters as expected, loaded from flash"
    )
