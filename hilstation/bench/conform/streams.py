"""Conformance checks of the SAMPLE and STATUS streams and the filter restarts they report (PROTOCOL.md 5.1, 6.3,
6.5)."""

from __future__ import annotations

import itertools

from hilstation.bench.conform.context import Board, expect, expect_frame
from hilstation.protocol.messages import (
    Ack,
    ResultCode,
    Sample,
    SampleFlag,
    Status,
    StreamMask,
    StreamStart,
    StreamStop,
)

SAMPLES = 100


def _samples(b: Board, n: int, *, since: int, timeout_s: float = 10.0) -> list[Sample]:
    """The first n SAMPLEs received from frame index `since` on."""
    got: list[Sample] = []
    mark = since
    while len(got) < n:
        frame = b.link.wait_for(lambda g: isinstance(g.message, Sample), timeout_s, since=mark)
        frame, sample = expect_frame(frame, Sample, f"only {len(got)} of {n} SAMPLEs arrived")
        got.append(sample)
        mark = b.link.frames.index(frame, mark) + 1
    return got


def sample_stream(b: Board) -> str:
    bad = b.ask(StreamStart(streams=0x04), Ack)
    expect(bad.result == ResultCode.BAD_ARGUMENT, f"STREAM_START with an unknown bit: {bad!r}")
    before = b.status()
    mark = len(b.link.frames)
    ack = b.ask(StreamStart(streams=int(StreamMask.SAMPLE)), Ack)
    expect(ack.result == ResultCode.OK and ack.detail == int(StreamMask.SAMPLE), f"STREAM_START: {ack!r}")
    samples = _samples(b, SAMPLES, since=mark)
    stop = b.ask_got(StreamStop(streams=int(StreamMask.SAMPLE)))
    expect(isinstance(stop.message, Ack) and stop.message.detail == 0, f"STREAM_STOP: {stop.message!r}")
    b.link.listen(0.3)
    after = [g for g in b.link.frames[b.link.frames.index(stop) + 1 :] if isinstance(g.message, Sample)]
    expect(not after, f"{len(after)} SAMPLEs after the STREAM_STOP ACK")
    streamed = [g.message for g in b.link.frames[mark : b.link.frames.index(stop)] if isinstance(g.message, Sample)]
    dropped = b.status().samples_dropped - before.samples_dropped
    period = b.info.sample_period_us
    generation = before.param_generation
    for x, y in itertools.pairwise(streamed):
        steps = y.sample_seq - x.sample_seq
        expect(steps >= 1, f"sample_seq went from {x.sample_seq} to {y.sample_seq}")
        dt = y.device_time_us - x.device_time_us
        expect(
            dt == steps * period, f"samples {x.sample_seq} and {y.sample_seq} are {dt} us apart, not {steps} x {period}"
        )
    missing = streamed[-1].sample_seq - streamed[0].sample_seq + 1 - len(streamed)
    expect(missing == dropped, f"{missing} samples missing from the stream, {dropped} counted as dropped")
    expect(all(s.param_generation == generation for s in samples), "param_generation differs from STATUS's")
    lost = f"; {missing} not sent, each counted in samples_dropped" if missing else ", none dropped"
    return f"{len(streamed)} samples, {period} us apart in device time{lost}; none after STREAM_STOP's ACK"


def status_stream(b: Board) -> str:
    mark = len(b.link.frames)
    b.ask(StreamStart(streams=int(StreamMask.STATUS)), Ack)
    times: list[int] = []
    while len(times) < 3:
        got = b.link.wait_for(lambda g: isinstance(g.message, Status) and not g.header.is_reply, 5.0, since=mark)
        frame, status = expect_frame(got, Status, f"only {len(times)} STATUS frames in the stream")
        times.append(status.uptime_ms)
        mark = b.link.frames.index(frame, mark) + 1
    b.ask(StreamStop(streams=int(StreamMask.STATUS)), Ack)
    expect(all(t % 1000 == 0 for t in times), f"STATUS at uptime {times} ms, not at whole seconds")
    expect(all(y - x == 1000 for x, y in itertools.pairwise(times)), f"STATUS at {times} ms, not 1 s apart")
    return f"STATUS at uptime {', '.join(map(str, times))} ms: every whole second"


def _first_of_generation(b: Board, generation: int, since: int) -> tuple[Sample, bool]:
    """The first SAMPLE of `generation` received since frame `since`, and whether it is the generation's first
    sample for sure (the sample before it, of the generation before, was received too: none was dropped)."""
    got = b.link.wait_for(
        lambda g: isinstance(g.message, Sample) and g.message.param_generation == generation, 5.0, since=since
    )
    frame, first = expect_frame(got, Sample, f"no SAMPLE of generation {generation}")
    at = b.link.frames.index(frame, since)
    before = next((g.message for g in reversed(b.link.frames[since:at]) if isinstance(g.message, Sample)), None)
    return first, before is not None and before.sample_seq + 1 == first.sample_seq


def filter_reset(b: Board) -> str:
    b.ask(StreamStart(streams=int(StreamMask.SAMPLE)), Ack)
    for _ in range(3):  # the change's first sample must be seen: a host too slow to read it tries again
        b.link.listen(0.05)
        mark = len(b.link.frames)
        window = b.set("gyro_avg_len", b.other_bits("gyro_avg_len"))
        first, sure = _first_of_generation(b, window.generation, mark)
        if sure:
            break
    expect(sure, "the first sample after a window change was dropped three times: the rule was not tried")
    expect(bool(first.sample_flags & SampleFlag.FILTER_RESET), "a window change: its first sample has no FILTER_RESET")
    mark = len(b.link.frames)
    constant = b.set("cf_b", b.other_bits("cf_b"))
    first, _ = _first_of_generation(b, constant.generation, mark)
    expect(not first.sample_flags & SampleFlag.FILTER_RESET, "a new b set FILTER_RESET")
    b.ask(StreamStop(streams=int(StreamMask.SAMPLE)), Ack)
    b.link.listen(0.05)
    quiet = b.set("gyro_avg_len", b.other_bits("gyro_avg_len"))
    b.link.listen(0.1)  # the restarted chain's first sample is made, not sent
    mark = len(b.link.frames)
    b.ask(StreamStart(streams=int(StreamMask.SAMPLE)), Ack)
    first = _samples(b, 1, since=mark)[0]
    b.stop_streams()
    expect(first.param_generation == quiet.generation, f"generation {first.param_generation}, not {quiet.generation}")
    expect(not first.sample_flags & SampleFlag.FILTER_RESET, "the first streamed sample after a quiet change has it")
    return "window change: FILTER_RESET on its first sample; new b: none; change while stopped: none when streamed"
