"""Conformance checks of SAVE, REBOOT and what a new boot starts with (PROTOCOL.md 5.4, 6.4, 6.5)."""

from __future__ import annotations

import itertools
import time

from hilstation.bench.conform.context import SAVE_REPLY_S, Board, expect, expect_frame
from hilstation.bench.conform.streams import _samples
from hilstation.bench.conform.wire import UNKNOWN_TYPE, body, nack_to
from hilstation.device.raw import Got
from hilstation.protocol import PROTOCOL_MAJOR, encode_message, encode_payload
from hilstation.protocol.messages import (
    REBOOT_MAGIC,
    Ack,
    Hello,
    Nack,
    NackReason,
    ParamGet,
    Reboot,
    ResultCode,
    Sample,
    Save,
    SaveResult,
    StatusFlag,
    StatusRequest,
    StreamMask,
    StreamStart,
)

BOOT_S = 10.0  # the longest a check waits for a board to come back


def save_slots(b: Board) -> str:
    s0 = b.status()
    b.set("cf_b", b.other_bits("cf_b"))
    expect(bool(b.status().status_flags & StatusFlag.PARAMS_DIRTY), "a changed value does not show PARAMS_DIRTY")
    streamed_from = len(b.link.frames)
    b.ask(StreamStart(streams=int(StreamMask.SAMPLE)), Ack)
    b.link.listen(0.05)
    sent = time.monotonic()
    first = b.ask(Save(), SaveResult, timeout_s=SAVE_REPLY_S)
    took_ms = (time.monotonic() - sent) * 1000
    b.saved = True
    expect(first.result == ResultCode.OK, f"SAVE: {first!r}")
    want = 0 if s0.flash_slot not in (0, 1) else 1 - s0.flash_slot
    expect(first.slot == want, f"SAVE wrote slot {first.slot}; the one not holding the newest image is {want}")
    b.link.listen(0.3)
    b.stop_streams()
    s1 = b.status()
    expect(s1.flash_slot == first.slot, f"STATUS flash_slot {s1.flash_slot} after saving slot {first.slot}")
    expect(not s1.status_flags & (StatusFlag.PARAMS_DIRTY | StatusFlag.FLASH_ERROR), f"flags {s1.status_flags}")
    expect(not b.get("cf_b").value_flags & 2, "PARAM_VALUE still says the value differs from flash")
    seqs = [g.message.sample_seq for g in b.link.frames[streamed_from:] if isinstance(g.message, Sample)]
    dropped = s1.samples_dropped - s0.samples_dropped
    gaps = sum(y - x - 1 for x, y in itertools.pairwise(seqs) if y > x)
    expect(gaps == dropped, f"{gaps} samples missing from the stream, {dropped} counted as dropped")
    second = b.ask(Save(), SaveResult, timeout_s=SAVE_REPLY_S)
    expect(second.result == ResultCode.OK and second.slot == 1 - first.slot, f"a second SAVE: {second!r}")
    expect(second.save_counter == first.save_counter + 1, f"save_counter {first.save_counter} -> {second.save_counter}")
    expect(took_ms <= 500 + 100, f"SAVE answered after {took_ms:.0f} ms (limit 500 ms)")
    return (
        f"slot {first.slot} then {second.slot}, counter {first.save_counter} -> {second.save_counter}, answered in "
        f"{took_ms:.0f} ms; not dirty after; {gaps} samples not taken during the save, counted as dropped"
    )


def _first_new_boot_index(frames: list[Got], after: int) -> int | None:
    """Index of the first frame of the new boot after frame `after`: its seq starts at 0 (PROTOCOL.md 6.4)."""
    return next((i for i in range(after + 1, len(frames)) if frames[i].header.seq == 0), None)


def reboot(b: Board) -> str:
    old = b.hello()
    saved = b.get("cf_b").value_bits
    b.set("cf_b", b.other_bits("cf_b"))  # an unsaved change: the new boot must not have it
    b.stop_streams()
    wrong = b.ask(Reboot(magic=0x12345678), Ack)
    expect(wrong.result == ResultCode.BAD_ARGUMENT, f"REBOOT with a wrong magic: {wrong!r}")
    expect(b.hello().boot_id == old.boot_id, "a refused REBOOT rebooted the board")
    # REBOOT and, in the same write, a HELLO: a board that reads on after its ACK answers from the old boot
    reboot_seq, race_seq = b.link.next_seq(), b.link.next_seq()
    mark = len(b.link.frames)
    b.link.send_bytes(
        encode_message(Reboot(magic=REBOOT_MAGIC), seq=reboot_seq)
        + encode_message(Hello(proto_major=1, proto_minor=1), seq=race_seq)
    )
    got = b.link.reply_to(reboot_seq, 1.0, since=mark)
    ack, _ = expect_frame(got, Ack, f"REBOOT: {got!r}")
    acked_at = ack.at_s
    b.rebooted = True
    late = [b.link.send(StatusRequest()), b.link.send(Hello(proto_major=1, proto_minor=1))]  # right after the ACK
    ack_index = b.link.frames.index(ack)
    first_reply: Got | None = None
    deadline = time.monotonic() + BOOT_S
    while first_reply is None and time.monotonic() < deadline:
        probe = b.link.send(StatusRequest())  # before HELLO: answered WRONG_STATE once the new boot listens
        first_reply = b.link.wait_for(
            lambda g, seq=probe: g.header.is_reply and g.header.ack_seq == seq and isinstance(g.message, Nack),  # type: ignore[misc]
            0.1,
            since=mark,
        )
    first_reply, nack = expect_frame(
        first_reply, Nack, f"the board did not answer within {BOOT_S:g} s of its REBOOT ACK"
    )
    # the new boot's frames start at seq 0, or at the latest with the WRONG_STATE answer (no HELLO yet)
    new_at = _first_new_boot_index(b.link.frames, ack_index)
    reply_at = b.link.frames.index(first_reply, ack_index)
    new_at = reply_at if new_at is None else min(new_at, reply_at)
    old_replies = [
        type(g.message).__name__
        for g in b.link.frames[ack_index + 1 : new_at]
        if g.header.is_reply and g.header.ack_seq in (race_seq, *late)
    ]
    expect(not old_replies, f"after its REBOOT ACK the old boot went on answering: {', '.join(old_replies)}")
    first_seq = b.link.frames[new_at].header.seq
    expect(first_seq == 0, f"the new boot's first whole frame has seq {first_seq}: its first frame was lost or not 0")
    silent_ms = (b.link.frames[new_at].at_s - acked_at) * 1000
    expect(nack.reason == NackReason.WRONG_STATE, f"a request before HELLO: {nack!r}, not WRONG_STATE")
    order = _before_hello_order(b)
    info = b.hello()
    expect(
        info.boot_id not in (0, old.boot_id), f"boot_id 0x{info.boot_id:08X} after a reboot (was 0x{old.boot_id:08X})"
    )
    expect(b.get("cf_b").value_bits == saved, "after the reboot cf_b is not the saved value")
    st = b.status()
    expect(not st.status_flags & StatusFlag.PARAMS_DIRTY, "the new boot reports values that differ from flash")
    return (
        f"no reply from the old boot after the ACK; new boot's first frame seq 0, {silent_ms:.0f} ms after the ACK; "
        f"before HELLO: {order}; boot_id 0x{old.boot_id:08X} -> 0x{info.boot_id:08X}; saved values back, unsaved lost"
    )


def _before_hello_order(b: Board) -> str:
    """The receive checks still come first before HELLO (PROTOCOL.md 1.3, steps 4, 5 and 7)."""
    seen = []
    for frame_body, reason in (
        (body(0x01, b.link.next_seq(), bytes(4), version=PROTOCOL_MAJOR + 1), NackReason.BAD_VERSION),
        (body(UNKNOWN_TYPE, b.link.next_seq()), NackReason.UNKNOWN_TYPE),
        (body(Sample.TYPE, b.link.next_seq(), encode_payload(Sample())), NackReason.NOT_A_REQUEST),
        (body(ParamGet.TYPE, b.link.next_seq(), bytes(2)), NackReason.WRONG_STATE),
    ):
        nack = nack_to(b, frame_body)
        expect(nack.reason == reason, f"before HELLO: {NackReason(nack.reason).name}, not {reason.name}")
        seen.append(reason.name)
    return ", ".join(seen)


def boot_numbering(b: Board) -> str:
    expect(b.rebooted, "needs the reboot check before it")
    st = b.status()
    mark = len(b.link.frames)
    b.ask(StreamStart(streams=int(StreamMask.SAMPLE)), Ack)
    samples = _samples(b, 50, since=mark)
    b.stop_streams()
    period = b.info.sample_period_us
    origins = {s.device_time_us - s.sample_seq * period for s in samples}
    expect(len(origins) == 1, f"device_time_us - sample_seq x period takes {len(origins)} values")
    t0 = origins.pop()
    expect(0 <= t0 <= 10_000_000, f"sample 0 would have been read {t0} us after the reset")
    expect(st.samples_produced <= samples[0].sample_seq + 1, "samples_produced did not restart at the boot")
    return f"sample k read at {t0} us + k x {period} us since the reset; counters restarted"
