"""Conformance checks of the parameter table, its result codes, generations and transactions (PROTOCOL.md 5)."""

from __future__ import annotations

from hilstation.bench.conform.context import Board, RuleFailedError, expect, expect_frame
from hilstation.protocol import PARAM_SPECS, PARAMS_BY_NAME, SCHEMA_HASH, schema_hash, staged_crc, to_bits
from hilstation.protocol.messages import (
    Ack,
    LoadDefaults,
    Log,
    LogLevel,
    ParamDescribe,
    ParamDescription,
    ParamFlag,
    ParamGet,
    ParamSet,
    ParamSetResult,
    ParamType,
    ParamValue,
    ResultCode,
    Save,
    SaveResult,
    Status,
    StatusFlag,
    StreamMask,
    StreamStart,
    TxnAbort,
    TxnBegin,
    TxnCommit,
    TxnResult,
)
from hilstation.protocol.paramspec import ParamSpec

NAN_BITS = 0x7FC00000
TXN_TIMEOUT_MS = 5000


def describe(b: Board) -> str:
    specs: list[ParamSpec] = []
    for index in range(b.info.param_count):
        d = b.ask(ParamDescribe(index=index), ParamDescription)
        expect(d.index == index and d.result == ResultCode.OK, f"index {index}: {d!r}")
        spec = ParamSpec(
            d.param_id,
            d.name,
            ParamType(d.param_type),
            d.unit,
            d.min_bits,
            d.max_bits,
            d.default_bits,
            ParamFlag(d.param_flags),
        )
        expect(spec.in_range(d.default_bits), f"{d.name}: default outside [min, max]")
        specs.append(spec)
    past = b.ask(ParamDescribe(index=b.info.param_count), ParamDescription)
    expect(past.result == ResultCode.UNKNOWN_PARAM, f"index past the table: {past!r}")
    described = schema_hash(specs)
    expect(
        described == b.info.schema_hash,
        f"the descriptions hash to 0x{described:08X}, DEVICE_INFO says 0x{b.info.schema_hash:08X}",
    )
    expect(described == SCHEMA_HASH, f"schema 0x{described:08X} is not params.toml's 0x{SCHEMA_HASH:08X}")
    return f"{len(specs)} descriptions, hashing to DEVICE_INFO's 0x{described:08X}; index {len(specs)}: UNKNOWN_PARAM"


def get_every_parameter(b: Board) -> str:
    for spec in PARAM_SPECS:
        v = b.ask(ParamGet(param_id=spec.id), ParamValue)
        expect(v.result == ResultCode.OK and v.param_type == spec.type, f"{spec.name}: {v!r}")
        expect(spec.in_range(v.value_bits), f"{spec.name}: active value 0x{v.value_bits:08X} out of range")
    unknown = max(s.id for s in PARAM_SPECS) + 100
    v = b.ask(ParamGet(param_id=unknown), ParamValue)
    expect(v.result == ResultCode.UNKNOWN_PARAM and v.param_type == 0, f"unknown id {unknown}: {v!r}")
    return f"{len(PARAM_SPECS)} parameters read in range; id {unknown}: UNKNOWN_PARAM, type 0"


def set_refusals(b: Board) -> str:
    gen = b.status().param_generation
    avg, cf_b, base = PARAMS_BY_NAME["gyro_avg_len"], PARAMS_BY_NAME["cf_b"], PARAMS_BY_NAME["base_rate_hz"]
    active_avg, active_b = b.get("gyro_avg_len").value_bits, b.get("cf_b").value_bits
    cases = [
        ("gyro_avg_len", avg.max_bits + 1, None, ResultCode.OUT_OF_RANGE, active_avg, avg.type),
        ("cf_b", NAN_BITS, None, ResultCode.OUT_OF_RANGE, active_b, cf_b.type),
        ("cf_b", to_bits(ParamType.F32, 0.5), int(ParamType.U32), ResultCode.WRONG_TYPE, active_b, cf_b.type),
        ("cf_b", to_bits(ParamType.F32, 0.5), 0, ResultCode.WRONG_TYPE, active_b, cf_b.type),
        ("base_rate_hz", base.default_bits, None, ResultCode.READ_ONLY, b.get("base_rate_hz").value_bits, base.type),
    ]
    for name, bits, ptype, result, value, real_type in cases:
        r = b.set(name, bits, ptype=ptype)
        expect(r.result == result, f"{name} <- 0x{bits:08X} (type {ptype}): result {r.result}, not {result.name}")
        expect(r.value_bits == value, f"{name}: refused, yet value_bits 0x{r.value_bits:08X} is not the active value")
        expect(r.param_type == real_type, f"{name}: param_type {r.param_type}, the parameter's is {real_type}")
    unknown = max(s.id for s in PARAM_SPECS) + 100
    res = b.ask(ParamSet(param_id=unknown, param_type=int(ParamType.U32), value_bits=1), ParamSetResult)
    expect(res.result == ResultCode.UNKNOWN_PARAM and res.param_type == 0, f"unknown id {unknown}: {res!r}")
    after = b.status().param_generation
    expect(after == gen, f"refused sets stepped the generation {gen} -> {after}")
    return "OUT_OF_RANGE (past max, NaN), WRONG_TYPE (also type 0), READ_ONLY, UNKNOWN_PARAM: value kept and returned"


def generation_steps(b: Board) -> str:
    g0 = b.status().param_generation
    same = b.set("gyro_avg_len", b.get("gyro_avg_len").value_bits)
    expect(same.result == ResultCode.OK and same.generation == g0, f"setting the active value: {same!r}")
    changed = b.set("gyro_avg_len", b.other_bits("gyro_avg_len"))
    expect(changed.generation == (g0 + 1) & 0xFFFF, f"a change stepped {g0} -> {changed.generation}")
    first = b.ask(LoadDefaults(), Ack)
    expect(first.result == ResultCode.OK, f"LOAD_DEFAULTS: {first!r}")
    again = b.ask(LoadDefaults(), Ack)
    expect(again.result == ResultCode.OK and again.detail == first.detail, f"LOAD_DEFAULTS at defaults: {again!r}")
    return f"equal value: no step; a change: {g0} -> {changed.generation}; LOAD_DEFAULTS at defaults: no step"


def _txn(b: Board, msg: TxnBegin | TxnCommit | TxnAbort) -> TxnResult:
    return b.ask(msg, TxnResult)


def transaction_applies_at_once(b: Board) -> str:
    tid = 0x7A01
    g0 = b.status().param_generation
    expect(_txn(b, TxnBegin(txn_id=tid)).result == ResultCode.OK, "TXN_BEGIN refused")
    expect(_txn(b, TxnBegin(txn_id=tid)).result == ResultCode.OK, "TXN_BEGIN of the open id again: not OK")
    staged = {}
    for name in ("cf_b", "gyro_avg_len"):
        spec = PARAMS_BY_NAME[name]
        bits = b.other_bits(name)
        r = b.set(name, bits)
        expect(r.result == ResultCode.OK and r.staged == 1 and r.value_bits == bits, f"{name} staged: {r!r}")
        expect(r.generation == g0, f"staging stepped the generation to {r.generation}")
        staged[spec.id] = (spec.type, bits)
    active = b.get("cf_b")
    expect(
        active.value_bits != staged[PARAMS_BY_NAME["cf_b"].id][1] and bool(active.value_flags & 1), f"GET: {active!r}"
    )
    expect(bool(b.status().status_flags & StatusFlag.TXN_OPEN), "STATUS does not show the open transaction")
    crc = staged_crc(staged)
    done = _txn(b, TxnCommit(txn_id=tid, staged_crc=crc))
    expect(done.result == ResultCode.OK and done.staged_count == 2, f"commit: {done!r}")
    expect(done.generation == (g0 + 1) & 0xFFFF, f"commit stepped {g0} -> {done.generation}, not one step")
    again = _txn(b, TxnCommit(txn_id=tid, staged_crc=crc))
    expect(again.result == ResultCode.OK and again.generation == done.generation, f"commit again: {again!r}")
    expect(b.get("cf_b").value_bits == staged[PARAMS_BY_NAME["cf_b"].id][1], "the committed value is not active")
    return f"2 staged, GET shows the active value (flag 1), commit applies both in one step ({g0} -> {done.generation})"


def transaction_rules(b: Board) -> str:
    a, other = 0x7A02, 0x7A03
    expect(_txn(b, TxnBegin(txn_id=0)).result == ResultCode.BAD_ARGUMENT, "TXN_BEGIN id 0 not BAD_ARGUMENT")
    expect(_txn(b, TxnBegin(txn_id=a)).result == ResultCode.OK, "TXN_BEGIN refused")
    r = _txn(b, TxnBegin(txn_id=other))
    expect(r.result == ResultCode.TRANSACTION_OPEN, f"another id while one is open: {r.result}")
    r = _txn(b, TxnCommit(txn_id=other, staged_crc=0))
    expect(r.result == ResultCode.NO_TRANSACTION, f"TXN_COMMIT of another id: {r.result}, not NO_TRANSACTION")
    r = _txn(b, TxnAbort(txn_id=other))
    expect(r.result == ResultCode.NO_TRANSACTION, f"TXN_ABORT of another id: {r.result}, not NO_TRANSACTION")
    expect(bool(b.status().status_flags & StatusFlag.TXN_OPEN), "another id's commit or abort closed the transaction")
    staged_bits = b.other_bits("cf_b")
    b.set("cf_b", staged_bits)
    refused = b.set("cf_b", NAN_BITS)
    expect(
        refused.result == ResultCode.OUT_OF_RANGE and refused.value_bits == staged_bits,
        f"a refused set after staging returned 0x{refused.value_bits:08X}, not the staged 0x{staged_bits:08X}",
    )
    r = _txn(b, TxnCommit(txn_id=a, staged_crc=0x12345678))
    expect(r.result == ResultCode.CRC_MISMATCH, f"commit with a wrong CRC: {r.result}")
    expect(bool(b.status().status_flags & StatusFlag.TXN_OPEN), "CRC_MISMATCH closed the transaction")
    save = b.ask(Save(), SaveResult)
    expect(save.result == ResultCode.BUSY, f"SAVE in a transaction: {save.result}")
    defaults = b.ask(LoadDefaults(), Ack)
    expect(defaults.result == ResultCode.BUSY, f"LOAD_DEFAULTS in a transaction: {defaults.result}")
    expect(_txn(b, TxnAbort(txn_id=a)).result == ResultCode.OK, "TXN_ABORT refused")
    expect(_txn(b, TxnAbort(txn_id=a)).result == ResultCode.NO_TRANSACTION, "a second TXN_ABORT not NO_TRANSACTION")
    g = b.status().param_generation
    expect(_txn(b, TxnBegin(txn_id=a + 2)).result == ResultCode.OK, "TXN_BEGIN refused")
    empty = _txn(b, TxnCommit(txn_id=a + 2, staged_crc=0))
    expect(empty.result == ResultCode.OK and empty.staged_count == 0 and empty.generation == g, f"empty: {empty!r}")
    expect(_txn(b, TxnBegin(txn_id=a + 3)).result == ResultCode.OK, "TXN_BEGIN refused")
    spec = PARAMS_BY_NAME["cf_b"]
    same = b.get("cf_b").value_bits
    b.set("cf_b", same)
    unchanged = _txn(b, TxnCommit(txn_id=a + 3, staged_crc=staged_crc({spec.id: (spec.type, same)})))
    expect(unchanged.result == ResultCode.OK and unchanged.generation == g, f"unchanged values: {unchanged!r}")
    return (
        "id 0: BAD_ARGUMENT; another id: TRANSACTION_OPEN (begin), NO_TRANSACTION (commit, abort; still open); "
        "a refusal returns the staged value; CRC_MISMATCH keeps it open; SAVE, LOAD_DEFAULTS BUSY; "
        "empty and unchanged commits: no step"
    )


def _kept_open(b: Board, tid: int) -> None:
    """Opens transaction tid and keeps it open past 5 s with STATUS_REQUESTs alone. Fails when it was aborted
    although they came less than 4 s apart; starts over when the host itself was too slow to send them."""
    for _ in range(3):
        expect(_txn(b, TxnBegin(txn_id=tid)).result == ResultCode.OK, "TXN_BEGIN refused")
        begun = last = b.uptime_ms()
        longest = 0
        while last - begun < TXN_TIMEOUT_MS + 2000:
            b.link.listen(0.01)
            status = b.status()
            longest, last = max(longest, status.uptime_ms - last), status.uptime_ms
            if not status.status_flags & StatusFlag.TXN_OPEN:
                expect(
                    longest >= TXN_TIMEOUT_MS - 1000,
                    f"aborted at {last - begun} ms although STATUS_REQUESTs came at most {longest} ms apart",
                )
                break  # this host paused for seconds: try again
        else:
            return
    raise RuleFailedError("this host could not send a request every 4 s of device time: the rule was not tried")


def transaction_timeout(b: Board) -> str:
    tid = 0x7A10
    b.ask(StreamStart(streams=int(StreamMask.STATUS)), Ack)
    _kept_open(b, tid)
    mark = quiet_mark = len(b.link.frames)
    quiet_from = b.status().uptime_ms  # the last request
    seen_open_late = seen_closed = False
    deadline_ms = quiet_from + TXN_TIMEOUT_MS + 2000
    while True:
        got = b.link.wait_for(lambda g: isinstance(g.message, Status) and not g.header.is_reply, 10.0, since=mark)
        got, st = expect_frame(got, Status, "the STATUS stream stopped")
        mark = b.link.frames.index(got) + 1
        idle = st.uptime_ms - quiet_from
        is_open = bool(st.status_flags & StatusFlag.TXN_OPEN)
        if idle < TXN_TIMEOUT_MS - 1000:
            expect(is_open, f"aborted after {idle} ms without a request (5 s is the rule)")
            seen_open_late = True
        elif idle > TXN_TIMEOUT_MS + 1000:
            expect(not is_open, f"still open after {idle} ms without a request")
            seen_closed = True
        if st.uptime_ms >= deadline_ms:
            break
    warned = any(isinstance(g.message, Log) and g.message.level >= LogLevel.WARNING for g in b.link.frames[quiet_mark:])
    b.stop_streams()
    expect(seen_open_late and seen_closed, "the STATUS stream did not cover the timeout")
    expect(warned, "no LOG warning when the transaction was aborted")
    closed = _txn(b, TxnAbort(txn_id=tid))
    expect(closed.result == ResultCode.NO_TRANSACTION, f"after the timeout TXN_ABORT answered {closed.result}")
    return "kept open 7 s by STATUS_REQUESTs alone; aborted 5 s after the last request, with a LOG warning"


def restore_parameters(b: Board) -> None:
    """Puts back the values found at the start (PARAM_SET outside a transaction, writable ones only)."""
    for spec in PARAM_SPECS:
        bits = b.original.get(spec.id)
        if bits is None or spec.read_only:
            continue
        b.set(spec.name, bits)
