"""`hilstation protocol conform`: a board checked against the device-side rules of PROTOCOL.md.

Each rule is a check (wire.py, params.py, streams.py, boot.py) run in order on one RawLink; a check that
fails is reported with what it saw and the run goes on. The checks change parameters, write the flash
and reboot the board; at the end the parameters found at the start are put back (and saved, when a check
saved), so the board is left as it was but for its flash save counter.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from hilstation.bench.conform import boot, params, streams, wire
from hilstation.bench.conform.context import Board, RuleFailedError
from hilstation.bench.progress import ProgressFn, Step, ignore_progress
from hilstation.device.raw import RawLink
from hilstation.errors import HilstationError
from hilstation.protocol import PARAM_SPECS
from hilstation.protocol.messages import DeviceInfo, Hello, ParamGet, ParamValue, ResultCode, Save, SaveResult

CheckFn = Callable[[Board], str]


@dataclass(frozen=True, slots=True)
class Rule:
    """One rule of the spec and the check that tries it."""

    name: str
    section: str  # of PROTOCOL.md
    check: CheckFn


RULES: tuple[Rule, ...] = (
    Rule("handshake", "3, 6.4", wire.device_info),
    Rule("hello-any-version", "2.1", wire.hello_names_any_version),
    Rule("every-request-replies", "3", wire.every_request_replies),
    Rule("header-fields-ignored", "1.1", wire.header_fields_ignored),
    Rule("bad-version", "1.3, 2.2", wire.bad_version),
    Rule("unknown-type", "1.3", wire.unknown_type),
    Rule("not-a-request", "1.3", wire.not_a_request),
    Rule("malformed", "1.3", wire.malformed),
    Rule("damaged-frames", "1, 1.3", wire.damaged_frames),
    Rule("payload-lengths", "1, 2.1", wire.payload_lengths),
    Rule("rx-frames-ok", "1.3", wire.frames_ok_counter),
    Rule("retry-cache", "6.2", wire.retry_is_answered_not_redone),
    Rule("hello-empties-cache", "6.2", wire.hello_empties_the_cache),
    Rule("reply-time", "6.2", wire.reply_latency),
    Rule("describe", "5, 5.2", params.describe),
    Rule("get", "5", params.get_every_parameter),
    Rule("set-refusals", "5.1", params.set_refusals),
    Rule("generation", "5.1", params.generation_steps),
    Rule("sample-stream", "6.3, 6.5", streams.sample_stream),
    Rule("status-stream", "6.5", streams.status_stream),
    Rule("filter-reset", "5.1", streams.filter_reset),
    Rule("txn-at-once", "5.3", params.transaction_applies_at_once),
    Rule("txn-rules", "5.1, 5.3", params.transaction_rules),
    Rule("txn-timeout", "5.3", params.transaction_timeout),
    Rule("save", "5.4", boot.save_slots),
    Rule("reboot", "1.3, 6.4", boot.reboot),
    Rule("boot-numbering", "6.5", boot.boot_numbering),
)


@dataclass(frozen=True, slots=True)
class Outcome:
    """How one rule fared: passed, and what was seen (or why it failed); seconds of wall time it took."""

    rule: Rule
    passed: bool
    detail: str
    seconds: float


@dataclass(frozen=True, slots=True)
class Report:
    """A conformance run: the board, each rule's outcome, and what was done to put the board back."""

    port: str
    info: DeviceInfo
    outcomes: tuple[Outcome, ...]
    restored: str

    @property
    def passed(self) -> bool:
        return all(o.passed for o in self.outcomes)


class ConformError(HilstationError):
    """The board could not be checked at all (no handshake)."""

    exit_code = 4


def _handshake(link: RawLink) -> DeviceInfo:
    for _ in range(10):
        got = link.request(Hello(proto_major=1, proto_minor=1), timeout_s=0.3)
        if got is not None and isinstance(got.message, DeviceInfo):
            return got.message
    raise ConformError(f"{link.name}: no DEVICE_INFO in answer to HELLO (is it a hilstation board?)")


def _originals(b: Board) -> None:
    for spec in PARAM_SPECS:
        got = b.link.request(ParamGet(param_id=spec.id), timeout_s=0.5)
        if got is not None and isinstance(got.message, ParamValue) and got.message.result == ResultCode.OK:
            b.original[spec.id] = got.message.value_bits


def _put_back(b: Board) -> str:
    try:
        b.stop_streams()
        b.hello()
        params.restore_parameters(b)
        if not b.saved:
            return "parameters put back as found"
        result = b.ask(Save(), SaveResult, timeout_s=2.0)
        if result.result != ResultCode.OK:
            return f"parameters put back, but saving them failed ({result!r}): the flash holds the checks' values"
        return f"parameters put back as found and saved (flash slot {'AB'[result.slot]}, save {result.save_counter})"
    except (RuleFailedError, HilstationError) as exc:
        return f"could not put the parameters back ({exc}): check the board's values"


def run_conformance(
    port: str, *, only: tuple[str, ...] = (), progress: ProgressFn = ignore_progress, baudrate: int = 115200
) -> Report:
    """Runs the rules (all, or those named in `only`) against the board on `port`."""
    rules = tuple(r for r in RULES if not only or r.name in only)
    with RawLink.open(port, baudrate=baudrate) as link:
        board = Board(link, _handshake(link))
        _originals(board)
        outcomes: list[Outcome] = []
        for i, rule in enumerate(rules):
            progress(Step("conform", f"{rule.name} ({i + 1}/{len(rules)})", i / len(rules)))
            start = time.monotonic()
            try:
                board.stop_streams()
                detail, passed = rule.check(board), True
            except RuleFailedError as exc:
                detail, passed = str(exc), False
            except HilstationError as exc:  # the port failed: the board cannot be checked further
                detail, passed = f"the link failed: {exc}", False
            outcomes.append(Outcome(rule, passed, detail, time.monotonic() - start))
        restored = _put_back(board)
        return Report(port, board.info, tuple(outcomes), restored)


def rule_names() -> tuple[str, ...]:
    return tuple(r.name for r in RULES)
