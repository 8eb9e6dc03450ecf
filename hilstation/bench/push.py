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

The steps are _Push's methods, in the order of Stage; a step that fails once the board has been read leaves
through _Push.fail, which puts the board back (bench/push_recovery.py) and raises.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any, NoReturn

from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress, say
from hilstation.bench.push_recovery import PushLink, param_names, put_back, restore
from hilstation.calib.record_check import record_parameters
from hilstation.device import DeviceError, DeviceSession, PushError
from hilstation.device.errors import DeviceNackError
from hilstation.device.params import BoardValues, GenerationWatch, confirm_generation, read_values
from hilstation.device.push import CommitUnknownError, apply_changes, new_txn_id, save
from hilstation.device.reboot import reboot
from hilstation.device.session import StreamSink
from hilstation.errors import InternalError, UsageError
from hilstation.protocol import PARAMS_BY_ID, PARAMS_BY_NAME, Received, from_bits
from hilstation.protocol.messages import DeviceInfo, NackReason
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


class Stage(StrEnum):
    """The push's steps, in order; its progress reports carry their names."""

    CONNECT = "connect"
    PLAN = "plan"
    SNAPSHOT = "snapshot"
    APPLY = "apply"
    READ_BACK = "read-back"
    GENERATION = "generation"
    SAVE = "save"
    REBOOT = "reboot"
    FLASH = "flash"
    DONE = "done"


# From SAVE on, a failure may have left the new set in the board's flash: the way back puts the flash back too.
_FLASH_AT_STAKE = frozenset({Stage.SAVE, Stage.REBOOT})


@dataclass(frozen=True)
class _Target:
    """The values to push: parameter id -> value bits, the board they are for (None: any) and their source."""

    bits: dict[int, int]
    device_uid: str | None
    source: str


@dataclass(frozen=True)
class _Proven:
    """What the apply, read-back and generation steps proved. unsaved: the parameters whose value in the board's
    flash differs from the one it runs, as read back."""

    generation: int
    read_back: dict[int, int]
    unsaved: tuple[str, ...]


@dataclass(frozen=True)
class _Rebooted:
    """How long the board took to answer again after REBOOT (s), and its values as the new run read them."""

    reboot_s: float
    read_back: dict[int, int]


class _Push:
    """One push as a state machine: each public method is a step (Stage), run in order by push(); fail() is the
    one way out of a step that fails once the board has been read (the board put back, PushError raised)."""

    def __init__(self, req: PushRequest, progress: ProgressFn, cancel: Cancel, tap: StreamSink | None) -> None:
        self.req = req
        self.tap = tap
        self.progress = progress
        self.cancel = cancel
        self.stage = Stage.CONNECT
        self.watch = GenerationWatch()
        self.link = PushLink(req.port, self._on_stream)
        self._before: BoardValues | None = None
        self.expected: dict[int, int] = {}
        self.log: dict[str, Any] = {"port": req.port}
        self.txn_id = new_txn_id()
        self.saved = False  # the new values are in the board's flash (a SAVE succeeded and was not put back)

    @property
    def session(self) -> DeviceSession:
        return self.link.session

    @property
    def before(self) -> BoardValues:
        if self._before is None:
            raise InternalError("the push has no rollback point before it reads the board")
        return self._before

    def at(self, stage: Stage, line: str = "", fraction: float | None = None) -> None:
        """Enter a step; with a line, report it (a transient status, with the job's fraction done)."""
        self.stage = stage
        if line:
            self.progress(Step(stage, line, fraction))

    def say(self, line: str) -> None:
        """A lasting line of the current step (what the CLI prints)."""
        say(self.progress, self.stage, line)

    def fail(self, why: str, cause: BaseException | None = None) -> NoReturn:
        """The one way out of a failed step once the board has been read: the board back on its previous
        parameters (from SAVE on, its flash too: put_back), then PushError saying what the board runs now."""
        if self.stage in _FLASH_AT_STAKE:
            self.saved = False
            told = put_back(self.link, self.before, self.txn_id, why)
        else:
            told = restore(self.link, self.before, self.txn_id, why)
        raise PushError(told) from cause

    def _on_stream(self, item: Received) -> None:
        self.watch(item)
        if self.tap is not None:
            self.tap(item)

    # the steps, in order

    def connect(self) -> None:
        self.at(Stage.CONNECT, f"connecting to {self.req.port}", 0.0)
        self.link.open()

    def plan(self, known: _Target | None) -> PushPlan:
        """The target checked against this board, the board's values read (the rollback point) and the diff."""
        self.at(Stage.PLAN)
        req, session = self.req, self.session
        uid = session.info.device_uid.hex()
        target = known or _board_target(req, uid)
        if target.device_uid and target.device_uid != uid and not req.any_board:
            raise UsageError(
                f"{target.source} is for board {target.device_uid}, this is board {uid} (--any-board to push anyway)"
            )
        before = self._before = read_values(session)
        self.say(board_line(req.port, session.info, before))
        changes = plan_changes(before.bits, target.bits)
        self.expected = expected_values(before.bits, changes)
        rollback = req.rollback is not None
        self.say(
            f"{'rollback to' if rollback else 'push'} {target.source}: {len(changes)} of {len(target.bits)} differ"
        )
        for line in diff_table(changes):
            self.say(line)
        return PushPlan(target.source, session.info, before, target.bits, changes, self.expected, rollback)

    def carry_out(self, plan: PushPlan) -> PushOutcome:
        """From the rollback point to the log: apply and prove, then save and reboot as asked."""
        req, uid = self.req, plan.info.device_uid.hex()
        if req.expected_changes is not None and req.expected_changes != plan.changes:
            raise PushError("the board's values changed since the diff was shown; nothing was written (look again)")
        self.cancel.check("before the push: nothing was written")
        snapshot = self.write_rollback_point(plan)
        self.log.update(
            {
                "source": plan.source,
                "snapshot": None if snapshot is None else str(snapshot),
                "changes": _log_changes(plan.changes),
                "rollback": plan.rollback,
            }
        )
        saved: SaveOutcome | None = None
        rebooted: _Rebooted | None = None
        try:
            proven = self.apply(plan.changes)
            if req.save:
                self.cancel.check(f"after the push, before saving: the board runs the new values, unsaved ({snapshot})")
                saved = self.save_flash()
                if req.reboot:
                    self.cancel.check("after saving, before the reboot: the board runs the new values, saved")
                    rebooted = self.reboot_and_read_back()
        except (PushError, DeviceError) as exc:
            self._append_log(uid, f"failed: {exc}")
            if isinstance(exc, PushError):
                raise
            raise PushError(str(exc)) from exc
        except BaseException as exc:  # cancelled or interrupted between proven steps: say how far it got
            self._append_log(uid, f"stopped: {exc}")
            raise
        unsaved = proven.unsaved if saved is None else ()
        flash = flash_line(saved, unsaved, rollback=plan.rollback)
        self.at(Stage.FLASH)
        self.say(flash)
        log_path = self._append_log(uid, "ok", **_flash_log(saved, unsaved))
        self.at(Stage.DONE)
        self.say(f"logged to {log_path}")
        return PushOutcome(
            plan,
            dry_run=False,
            snapshot=snapshot,
            generation=proven.generation,
            saved=saved,
            reboot_s=None if rebooted is None else rebooted.reboot_s,
            log_path=log_path,
            read_back=proven.read_back if rebooted is None else rebooted.read_back,
            unsaved=unsaved,
            flash=flash,
        )

    def write_rollback_point(self, plan: PushPlan) -> Path | None:
        """The board's values before the push, as a snapshot; none for a push that changes nothing (rolling back
        to it would do nothing)."""
        self.at(Stage.SNAPSHOT)
        if not plan.changes:
            return None
        before = plan.before
        kind = "before-rollback" if plan.rollback else "before-push"
        uid = plan.info.device_uid.hex()
        path = write_snapshot(
            self.req.root, uid, before.bits, generation=before.generation, port=self.req.port, kind=kind
        )
        self.say(f"rollback point: {path} (generation {before.generation}): {values_line(before.bits)}")
        return path

    def apply(self, changes: tuple[Change, ...]) -> _Proven:
        """The changes in one transaction, every value read back, then samples of the new generation seen."""
        session, before = self.session, self.before
        self.at(Stage.APPLY, f"sending {len(changes)} parameters in one transaction" if changes else "", 0.2)
        generation = before.generation
        if changes:
            try:
                applied = apply_changes(session, changes, self.say, txn_id=self.txn_id)
            except CommitUnknownError as exc:
                self.fail(str(exc), exc)
            except PushError as exc:
                if not isinstance(exc.__cause__, DeviceError):
                    raise
                self.fail(str(exc), exc)  # the link or the board stopped answering: check it
            except (DeviceError, PortError) as exc:  # a reply lost before the commit: reconnect, abort, read back
                self.fail(f"the push failed before its commit ({exc})", exc)
            generation = applied.generation
            self.say(
                f"committed {applied.applied} parameters in one step: generation {before.generation} -> {generation}"
            )
        self.at(Stage.READ_BACK, "reading every parameter back", 0.5)
        try:
            after = read_values(session)
        except DeviceError as exc:
            self.fail(f"reading back failed ({exc})", exc)
        bad = mismatches(self.expected, after.bits)
        if bad:
            self.fail(f"read-back differs: {'; '.join(bad)}")
        self.say(f"read back bit for bit: all {len(after.bits)} parameters as expected")
        if changes:
            self.watch_generation(generation)
        return _Proven(generation, dict(after.bits), tuple(PARAMS_BY_ID[pid].name for pid in after.unsaved))

    def watch_generation(self, generation: int) -> None:
        self.at(Stage.GENERATION, f"waiting for samples of generation {generation}", 0.6)
        try:
            seen = confirm_generation(self.session, self.watch, generation, GENERATION_TIMEOUT_S)
        except DeviceError as exc:
            self.fail(f"watching the stream failed ({exc})", exc)
        if not seen:
            self.fail(f"no sample carried generation {generation} within {GENERATION_TIMEOUT_S:g} s")
        self.say(f"samples carry generation {generation}: the board computes with the new parameters")

    def save_flash(self) -> SaveOutcome:
        """SAVE, then nothing may differ from flash (read back)."""
        self.at(Stage.SAVE, "writing the board's flash", 0.75)
        session = self.session
        try:
            result = save(session)
            after = read_values(session)
        except DeviceNackError as exc:
            # a board that wants a new HELLO has restarted: a power cut or a reset while it wrote its flash
            restarted = exc.reason == NackReason.WRONG_STATE
            self.fail(f"the board restarted during SAVE ({exc})" if restarted else f"SAVE failed ({exc})", exc)
        except (PushError, DeviceError, PortError) as exc:  # refused, or the answer lost: flash may hold either set
            self.fail(f"SAVE failed ({exc})", exc)
        if after.unsaved:
            self.fail(f"after SAVE the board still reports unsaved values: {param_names(after.unsaved)}")
        slot = "AB"[result.slot] if result.slot < 2 else result.slot
        self.say(
            f"saved to flash slot {slot} (save #{result.save_counter}, image CRC 0x{result.image_crc:08X}); "
            "nothing differs from flash",
        )
        self.saved = True
        return SaveOutcome(result.slot, result.save_counter, result.image_crc)

    def reboot_and_read_back(self) -> _Rebooted:
        """REBOOT, a new run of the board waited for, and every value read back as that run loaded it."""
        self.at(Stage.REBOOT, "rebooting the board", 0.85)
        try:
            took = reboot(self.session, self.link.reconnect).after_s
            rebooted = read_values(self.session)
        except (PushError, DeviceError, PortError) as exc:
            self.fail(f"the reboot failed ({exc})", exc)
        bad = mismatches(self.expected, rebooted.bits)
        if bad:
            self.fail(f"after the reboot the board ran different values: {'; '.join(bad)}")
        if rebooted.unsaved:
            self.fail("after the reboot the board reported values that differ from its flash")
        self.say(
            f"rebooted: the board answered again after {took:.1f} s; read back after reboot: all "
            f"{len(rebooted.bits)} parameters as expected, loaded from flash",
        )
        return _Rebooted(took, dict(rebooted.bits))

    def _append_log(self, uid: str, outcome: str, **fields: Any) -> Path:
        return append_log(self.req.root, uid, {**self.log, "outcome": outcome, "saved": self.saved, **fields})


def _flash_log(saved: SaveOutcome | None, unsaved: tuple[str, ...]) -> dict[str, Any]:
    """What the push log says of the flash after a push that did not fail."""
    if saved is None:
        return {"unsaved": list(unsaved)}
    return {"flash_slot": "AB"[saved.slot] if saved.slot < 2 else saved.slot, "save_counter": saved.save_counter}


def _pre_target(req: PushRequest) -> _Target | None:
    """The target known before the port is opened (None: the board's own record or latest snapshot)."""
    if req.values is not None:
        return _Target(target_bits(dict(req.values), source="the staged edits"), None, "the staged edits")
    if req.rollback is None and req.record is not None:
        bits, uid = record_target(req.record)  # refused here, before the port is opened
        return _Target(bits, uid, str(req.record))
    if req.rollback not in (None, LATEST):
        path = Path(str(req.rollback))
        bits, snap_uid = snapshot_target(path)
        return _Target(bits, snap_uid, str(path))
    return None


def _board_target(req: PushRequest, uid: str) -> _Target:
    """The board's own record, or its latest rollback point."""
    path = latest_snapshot(req.root, uid) if req.rollback == LATEST else default_record_path(uid)
    bits, target_uid = snapshot_target(path) if req.rollback else record_target(path)
    return _Target(bits, target_uid, str(path))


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
    known = _pre_target(req)
    job = _Push(req, progress, cancel or Cancel(), tap)
    try:
        job.connect()
        plan = job.plan(known)
        if req.dry_run:
            job.at(Stage.DONE)
            job.say("dry run: nothing was written")
            return PushOutcome(plan, dry_run=True)
        return job.carry_out(plan)
    finally:
        job.link.close()
