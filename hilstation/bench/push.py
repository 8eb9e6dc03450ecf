"""The push workflow: a record's (or a snapshot's, or staged edits') parameters onto the board, proven and
optionally saved and rebooted.

Order: the target is checked against the schema (names, types, ranges) before the port is opened; the
board's current values are read and written as a rollback point; the diff is reported; only what differs
is sent, in one transaction committed with the CRC of the set; every value is read back and compared bit
for bit; the stream is watched until samples carry the new parameter generation. With save the board
writes its flash (two slots), with reboot it restarts and is read back again. A push that does not fail ends
with one line on what the board's flash holds, as read back (PushOutcome.flash), and the push log says
whether it was saved. On any failure the board is left on (or put back to) its previous parameters and the
PushError says what happened. Cancelling stops before the transaction (nothing written) or after a proven
step (the log says how far it got).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress, say
from hilstation.calib.record_check import record_parameters
from hilstation.device import DeviceError, DeviceSession, DeviceTimeoutError, LinkLostError, PushError
from hilstation.device.boot import BootMark, is_new_boot
from hilstation.device.errors import DeviceNackError
from hilstation.device.params import BoardValues, GenerationWatch, confirm_generation, read_values
from hilstation.device.push import CommitUnknownError, abort, apply_changes, new_txn_id, save
from hilstation.device.session import StreamSink
from hilstation.errors import UsageError
from hilstation.protocol import PARAMS_BY_ID, PARAMS_BY_NAME, Message, Received, from_bits
from hilstation.protocol.messages import (
    REBOOT_MAGIC,
    Ack,
    DeviceInfo,
    NackReason,
    Reboot,
    ResultCode,
    Status,
    StatusRequest,
)
from hilstation.push.plan import (
    Change,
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
REBOOT_ACK_S = 1.0  # the ACK to REBOOT, sent once
RECONNECT_TIMEOUT_S = 10.0
LATEST = "latest"


@dataclass(frozen=True)
class PushRequest:
    """What to push where.

    record: a calibration record (None: the board's own, calibration/<uid>.json). rollback: None, LATEST (the
    snapshot taken before the last push) or a snapshot path. values: parameter name -> value in the schema's
    units (staged edits from a UI), instead of a record. expected_changes: the diff the user confirmed; when
    given, a board whose diff differs by the time the push starts is refused (nothing written).
    """

    port: str
    record: Path | None = None
    rollback: str | None = None
    values: Mapping[str, float | int] | None = None
    save: bool = False
    reboot: bool = False
    dry_run: bool = False
    root: Path = Path("calibration")
    any_board: bool = False
    expected_changes: tuple[Change, ...] | None = None


@dataclass(frozen=True)
class PushPlan:
    """The board, its values before the push and what the push changes."""

    source: str
    info: DeviceInfo
    before: BoardValues
    target: dict[int, int]
    changes: tuple[Change, ...]
    expected: dict[int, int]
    rollback: bool


@dataclass(frozen=True)
class SaveOutcome:
    slot: int
    save_counter: int
    image_crc: int


@dataclass(frozen=True)
class PushOutcome:
    """What happened. generation: the board's parameter generation after the push. reboot_s: how long the
    board took to answer again after REBOOT (None without a reboot). unsaved: the parameters whose value in
    the board's flash differs from the one it runs, as read back after the push (none after a save). flash:
    one line saying what the board's flash holds, for every UI to show (empty for a dry run)."""

    plan: PushPlan
    dry_run: bool
    snapshot: Path | None = None
    generation: int | None = None
    saved: SaveOutcome | None = None
    reboot_s: float | None = None
    log_path: Path | None = None
    read_back: dict[int, int] = field(default_factory=dict)
    unsaved: tuple[str, ...] = ()
    flash: str = ""


def check_request(req: PushRequest) -> None:
    """The request's own consistency, before anything is read or opened (raises UsageError)."""
    if req.reboot and not req.save:
        raise UsageError("--reboot without --save would discard the pushed values; add --save")
    given = [n for n, on in (("a RECORD", req.record), ("--rollback", req.rollback), ("values", req.values)) if on]
    if len(given) > 1:
        raise UsageError("give a RECORD to push or --rollback [SNAPSHOT], not both")


def record_target(path: Path) -> tuple[dict[int, int], str | None]:
    """(parameter id -> value bits, the record's board uid) of a calibration record, checked against the schema."""
    checked = record_parameters(read_record(path), source=str(path))
    return checked.bits, checked.device_uid


def snapshot_target(path: Path) -> tuple[dict[int, int], str]:
    """(parameter id -> value bits, board uid) of a rollback snapshot, checked against the schema."""
    uid, bits, schema = read_snapshot(path)
    values = {
        name: from_bits(PARAMS_BY_NAME[name].type, b) for name, b in bits.items() if not PARAMS_BY_NAME[name].read_only
    }
    return target_bits(values, source=str(path), record_schema_hash=schema), uid


def diff_rows(changes: tuple[Change, ...]) -> list[tuple[str, str, str, str]]:
    """(name, unit, board value, new value) of each change, the values to their last bit as the CLI shows them."""
    return [
        (c.spec.name, c.spec.unit, format_value(c.spec, c.old_bits), format_value(c.spec, c.new_bits)) for c in changes
    ]


def board_line(port: str, info: DeviceInfo, values: BoardValues) -> str:
    """The board, its firmware and its parameter generation, on one line."""
    return (
        f"board {info.device_uid.hex()} ({info.board_name}, fw {info.fw_major}.{info.fw_minor}.{info.fw_patch}) "
        f"on {port}: schema 0x{info.schema_hash:08X} matches, parameter generation {values.generation}"
    )


def values_line(bits: Mapping[int, int]) -> str:
    """name=value for every parameter, in id order."""
    return ", ".join(
        f"{PARAMS_BY_ID[pid].name}={format_value(PARAMS_BY_ID[pid], b)}" for pid, b in sorted(bits.items())
    )


def flash_line(saved: SaveOutcome | None, unsaved: tuple[str, ...], *, rollback: bool) -> str:
    """What the board's flash holds after a push that did not fail, as read back: the line both UIs show."""
    what = "the rolled-back values" if rollback else "the pushed values"
    if saved is not None:
        slot = "AB"[saved.slot] if saved.slot < 2 else str(saved.slot)
        return f"flash: holds {what} (slot {slot}, save #{saved.save_counter}); a restart keeps them"
    if not unsaved:
        return f"flash: not saved, but it already holds {what} (read back); a restart keeps them"
    n = len(unsaved)
    return (
        f"flash: NOT saved: it holds other values of {n} parameter{'s' * (n != 1)} ({', '.join(unsaved)}); "
        f"a power cycle or reboot brings the flash's values back; --save keeps {what}"
    )


def _ro(pid: int) -> bool:
    return PARAMS_BY_ID[pid].read_only


def _log_changes(changes: tuple[Change, ...]) -> list[dict[str, Any]]:
    return [
        {
            "name": c.spec.name,
            "old": c.old,
            "new": c.new,
            "old_bits": f"0x{c.old_bits:08X}",
            "new_bits": f"0x{c.new_bits:08X}",
        }
        for c in changes
    ]


class _Push:
    """One push: the session, the values before it, and what to do when it fails."""

    def __init__(self, req: PushRequest, progress: ProgressFn, cancel: Cancel, tap: StreamSink | None) -> None:
        self.req = req
        self.tap = tap
        self.progress = progress
        self.cancel = cancel
        self.watch = GenerationWatch()
        self.session: DeviceSession | None = None
        self.before: BoardValues | None = None
        self.expected: dict[int, int] = {}
        self.log: dict[str, Any] = {"port": req.port}
        self.reboot_s = 0.0
        self.txn_id = new_txn_id()
        self.saved = False  # the new values are in the board's flash (a SAVE succeeded and was not put back)

    def say(self, stage: str, line: str) -> None:
        say(self.progress, stage, line)

    def open(self) -> DeviceSession:
        self.session = DeviceSession(self.req.port, on_stream=self._on_stream)
        return self.session

    def _on_stream(self, item: Received) -> None:
        self.watch(item)
        if self.tap is not None:
            self.tap(item)

    def close(self) -> None:
        if self.session is not None:
            self.session.close()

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

    def restore(self, why: str, *, flash_note: str = "; its flash was not written (no SAVE was sent)") -> str:
        """Put the board back on the values it had before the push; returns what happened, for the message.

        Tries the open session first; if it fails (a link that died without the reader noticing yet),
        reconnects and tries once more."""
        assert self.before is not None
        last: Exception | None = None
        for attempt in range(2):
            try:
                usable = attempt == 0 and self.session is not None and self.session.alive
                session = self.session if usable and self.session is not None else self.reconnect()
                return self._restore_on(session, why, reconnected=not usable) + flash_note
            except (DeviceError, PortError) as exc:
                last = exc
        return (
            f"{why}; the previous parameters could not be confirmed ({last}): "
            f"run `hilstation push --port {self.req.port} --rollback` when the board is back"
        )

    def put_back(self, why: str) -> str:
        """After a failure from SAVE on: the board's parameters back to what they were (restore), then its flash
        too, read back: a SAVE whose answer was lost may have written the new set. Flash is put back when it
        held the board's values before the push (nothing was unsaved then); the message says what the board
        runs and what its flash holds, as read back."""
        assert self.before is not None
        self.saved = False
        line = self.restore(why, flash_note="")
        try:
            session = self.session if self.session is not None and self.session.alive else self.reconnect()
            now = read_values(session)
            if mismatches(self.before.bits, now.bits):
                return line  # the parameters are not back: restore's message says so and what to do
            if not now.unsaved:
                return f"{line}, and its flash holds them (read back)"
            if self.before.unsaved:
                return f"{line}; its flash differs from them ({_names(now.unsaved)}), as it did before the push"
            save(session)
            again = read_values(session)
        except (DeviceError, PortError) as exc:
            return (
                f"{line}; what its flash holds could not be read ({exc}): run `hilstation probe --port {self.req.port}`"
            )
        if again.unsaved:
            return f"{line}; its flash still differs from them ({_names(again.unsaved)}): run --rollback --save"
        return f"{line}; its flash had been written with the new set and was saved back to them (read back)"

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


def _names(ids: tuple[int, ...]) -> str:
    return ", ".join(PARAMS_BY_ID[pid].name for pid in ids)


def _pre_target(req: PushRequest) -> tuple[dict[int, int] | None, str | None, str | None]:
    """The target known before the port is opened: (bits, its board uid, its source name), else Nones."""
    if req.values is not None:
        return target_bits(dict(req.values), source="the staged edits"), None, "the staged edits"
    if req.rollback is None and req.record is not None:
        bits, uid = record_target(req.record)  # refused here, before the port is opened
        return bits, uid, str(req.record)
    if req.rollback not in (None, LATEST):
        path = Path(str(req.rollback))
        bits, snap_uid = snapshot_target(path)
        return bits, snap_uid, str(path)
    return None, None, None


def push(
    req: PushRequest,
    progress: ProgressFn = ignore_progress,
    cancel: Cancel | None = None,
    *,
    tap: StreamSink | None = None,
) -> PushOutcome:
    """Run a push (or a dry run, or a rollback) as the module docstring says.

    Raises UsageError (bad request, wrong board: nothing opened or written), PushError (the message says what
    the board runs now), DeviceError/PortError (the board or port failed before anything was written) or
    CancelledError. tap: a watcher of the stream (a live view), called on the session's reader thread."""
    check_request(req)
    cancel = cancel or Cancel()
    target, target_uid, source = _pre_target(req)
    job = _Push(req, progress, cancel, tap)
    with contextlib.ExitStack() as stack:
        progress(Step("connect", f"connecting to {req.port}", 0.0))
        session = job.open()
        stack.callback(job.close)
        uid = session.info.device_uid.hex()
        if target is None:
            path = latest_snapshot(req.root, uid) if req.rollback == LATEST else default_record_path(uid)
            target, target_uid = snapshot_target(path) if req.rollback else record_target(path)
            source = str(path)
        assert source is not None
        if target_uid and target_uid != uid and not req.any_board:
            raise UsageError(f"{source} is for board {target_uid}, this is board {uid} (--any-board to push anyway)")
        before = job.before = read_values(session)
        job.say("plan", board_line(req.port, session.info, before))
        changes = plan_changes(before.bits, target)
        job.expected = expected_values(before.bits, changes)
        plan = PushPlan(source, session.info, before, target, changes, job.expected, req.rollback is not None)
        job.say("plan", f"{'rollback to' if req.rollback else 'push'} {source}: {len(changes)} of {len(target)} differ")
        for line in diff_table(changes):
            job.say("plan", line)
        if req.dry_run:
            job.say("done", "dry run: nothing was written")
            return PushOutcome(plan, dry_run=True)
        if req.expected_changes is not None and req.expected_changes != changes:
            raise PushError("the board's values changed since the diff was shown; nothing was written (look again)")
        cancel.check("before the push: nothing was written")
        snapshot: Path | None = None
        if changes:  # a push that changes nothing leaves no rollback point (rolling back to it would do nothing)
            snapshot = write_snapshot(
                req.root,
                uid,
                before.bits,
                generation=before.generation,
                port=req.port,
                kind="before-rollback" if req.rollback else "before-push",
            )
            job.say(
                "snapshot", f"rollback point: {snapshot} (generation {before.generation}): {values_line(before.bits)}"
            )
        job.log.update(
            {
                "source": source,
                "snapshot": None if snapshot is None else str(snapshot),
                "changes": _log_changes(changes),
                "rollback": bool(req.rollback),
            }
        )
        outcome: dict[str, Any] = {}
        try:
            outcome = _apply(job, changes)
            if req.save:
                cancel.check(f"after the push, before saving: the board runs the new values, unsaved ({snapshot})")
                outcome.update(_save(job))
        except (PushError, DeviceError) as exc:
            job.log.update({"outcome": f"failed: {exc}", "saved": job.saved})
            append_log(req.root, uid, job.log)
            if isinstance(exc, PushError):
                raise
            raise PushError(str(exc)) from exc
        except BaseException as exc:  # cancelled or interrupted between proven steps: say how far it got
            job.log.update({"outcome": f"stopped: {exc}", "saved": job.saved})
            append_log(req.root, uid, job.log)
            raise
        saved: SaveOutcome | None = outcome.get("saved")
        unsaved: tuple[str, ...] = outcome.get("unsaved", ())
        flash = flash_line(saved, unsaved, rollback=req.rollback is not None)
        job.say("flash", flash)
        job.log.update({"outcome": "ok", "saved": saved is not None})
        if saved is not None:
            job.log.update({"flash_slot": "AB"[saved.slot] if saved.slot < 2 else saved.slot})
            job.log.update({"save_counter": saved.save_counter})
        else:
            job.log["unsaved"] = list(unsaved)
        log_path = append_log(req.root, uid, job.log)
        job.say("done", f"logged to {log_path}")
    return PushOutcome(plan, dry_run=False, snapshot=snapshot, log_path=log_path, flash=flash, **outcome)


def _apply(job: _Push, changes: tuple[Change, ...]) -> dict[str, Any]:
    session = job.session
    assert session is not None and job.before is not None
    if changes:
        job.progress(Step("apply", f"sending {len(changes)} parameters in one transaction", 0.2))
        try:
            applied = apply_changes(session, changes, lambda line: job.say("apply", line), txn_id=job.txn_id)
        except CommitUnknownError as exc:
            raise PushError(job.restore(str(exc))) from exc
        except PushError as exc:
            if isinstance(exc.__cause__, DeviceError):  # the link or the board stopped answering: check it
                raise PushError(job.restore(str(exc))) from exc
            raise
        except (DeviceError, PortError) as exc:  # a reply lost before the commit: reconnect, abort, read back
            raise PushError(job.restore(f"the push failed before its commit ({exc})")) from exc
        generation = applied.generation
        job.say(
            "apply",
            f"committed {applied.applied} parameters in one step: generation {job.before.generation} -> {generation}",
        )
    else:
        generation = job.before.generation
    job.progress(Step("read-back", "reading every parameter back", 0.5))
    try:
        after = read_values(session)
    except DeviceError as exc:
        raise PushError(job.restore(f"reading back failed ({exc})")) from exc
    bad = mismatches(job.expected, after.bits)
    if bad:
        raise PushError(job.restore(f"read-back differs: {'; '.join(bad)}"))
    job.say("read-back", f"read back bit for bit: all {len(after.bits)} parameters as expected")
    if changes:
        job.progress(Step("generation", f"waiting for samples of generation {generation}", 0.6))
        try:
            seen = confirm_generation(session, job.watch, generation, GENERATION_TIMEOUT_S)
        except DeviceError as exc:
            raise PushError(job.restore(f"watching the stream failed ({exc})")) from exc
        if not seen:
            raise PushError(job.restore(f"no sample carried generation {generation} within {GENERATION_TIMEOUT_S:g} s"))
        job.say("generation", f"samples carry generation {generation}: the board computes with the new parameters")
    return {"generation": generation, "read_back": dict(after.bits), "unsaved": _unsaved(after)}


def _unsaved(values: BoardValues) -> tuple[str, ...]:
    return tuple(PARAMS_BY_ID[pid].name for pid in values.unsaved)


def _uptime_ms(session: DeviceSession) -> int:
    status = session.request(StatusRequest())
    if not isinstance(status, Status):
        raise PushError(f"STATUS_REQUEST answered {type(status).__name__}")
    return status.uptime_ms


def _mark(session: DeviceSession) -> BootMark:
    """The run of the board that answered the session's last handshake (a 1.0 board: its uptime asked for)."""
    info = session.info
    assert info is not None
    if info.boot_id:
        return BootMark.of(info, session.last_reply_seq)
    seq = session.last_reply_seq
    return BootMark.of(info, seq, uptime_ms=_uptime_ms(session))


def _reboot(job: _Push, session: DeviceSession) -> DeviceSession:
    """REBOOT, then handshake until a new boot of the board answers (PROTOCOL.md 6.4): a 1.1 board names its
    boot in DEVICE_INFO, so a reply of the old boot (a 1.0 board answers for a few ms after its ACK) is never
    taken for the new one; a 1.0 board is judged by its frame counter and uptime (device/boot.py)."""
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
                job.reboot_s = time.monotonic() - started
                return session
        except LinkLostError:
            session = job.reconnect()  # a board whose USB re-enumerates at reset: open the port again
        except DeviceError:
            pass  # still booting, or answered by the old run
        if time.monotonic() > deadline:
            if ack is None:
                raise PushError(
                    f"the board did not answer REBOOT and did not restart within {REBOOT_TIMEOUT_S:g} s; "
                    "the new values are active and saved"
                )
            raise PushError(f"the board did not come back within {REBOOT_TIMEOUT_S:g} s of REBOOT")


def _save(job: _Push) -> dict[str, Any]:
    session = job.session
    assert session is not None
    job.progress(Step("save", "writing the board's flash", 0.75))
    try:
        result = save(session)
        after = read_values(session)
    except DeviceNackError as exc:
        if exc.reason != NackReason.WRONG_STATE:
            raise PushError(job.put_back(f"SAVE failed ({exc})")) from exc
        # a board that wants a new HELLO has restarted: a power cut or a reset while it wrote its flash
        raise PushError(job.put_back(f"the board restarted during SAVE ({exc})")) from exc
    except (PushError, DeviceError, PortError) as exc:  # refused, or the answer lost: flash may hold either set
        raise PushError(job.put_back(f"SAVE failed ({exc})")) from exc
    if after.unsaved:
        raise PushError(job.put_back(f"after SAVE the board still reports unsaved values: {_names(after.unsaved)}"))
    job.say(
        "save",
        f"saved to flash slot {'AB'[result.slot] if result.slot < 2 else result.slot} (save #{result.save_counter}, "
        f"image CRC 0x{result.image_crc:08X}); nothing differs from flash",
    )
    saved = SaveOutcome(result.slot, result.save_counter, result.image_crc)
    job.saved = True
    if not job.req.reboot:
        return {"saved": saved, "unsaved": ()}
    job.cancel.check("after saving, before the reboot: the board runs the new values, saved")
    job.progress(Step("reboot", "rebooting the board", 0.85))
    try:
        session = _reboot(job, session)
        rebooted = read_values(session)
    except (PushError, DeviceError, PortError) as exc:
        raise PushError(job.put_back(f"the reboot failed ({exc})")) from exc
    took = job.reboot_s
    bad = mismatches(job.expected, rebooted.bits)
    if bad:
        raise PushError(job.put_back(f"after the reboot the board ran different values: {'; '.join(bad)}"))
    if rebooted.unsaved:
        raise PushError(job.put_back("after the reboot the board reported values that differ from its flash"))
    job.say(
        "reboot",
        f"rebooted: the board answered again after {took:.1f} s; read back after reboot: all "
        f"{len(rebooted.bits)} parameters as expected, loaded from flash",
    )
    return {"saved": saved, "reboot_s": took, "read_back": dict(rebooted.bits), "unsaved": ()}
