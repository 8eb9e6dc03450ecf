"""The verify workflow: does the board run the filter chain the host predicts, with its live parameters?

Streams raw samples with the board's own filtered pitch and roll, reads the board's live parameters, runs
the host chain (hilstation.filters) on the raw samples and reports the largest difference. The host joins
the stream mid-run: it warms its pre-filters up on the first samples and starts its complementary filter
from the board's own angle, then computes every later step itself (docs/filter-chain.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress
from hilstation.device import DeviceSession
from hilstation.device.collect import StreamCollector
from hilstation.device.params import read_values, sample_stream
from hilstation.device.session import StreamSink
from hilstation.errors import UsageError
from hilstation.filters import FilterParams
from hilstation.filters.board import params_of_device
from hilstation.protocol import Received
from hilstation.protocol.messages import Sample
from hilstation.verify.replay import DEFAULT_TOLERANCE_DEG, BoardStream, Comparison, compare, warmup

__all__ = ["DEFAULT_TOLERANCE_DEG", "Verification", "VerifyRequest", "verify"]


@dataclass(frozen=True)
class VerifyRequest:
    """duration_s: device time to stream. tolerance_deg: the largest allowed board - host difference."""

    port: str
    duration_s: float = 60.0
    tolerance_deg: float = DEFAULT_TOLERANCE_DEG


@dataclass(frozen=True)
class Verification:
    """The comparison and what it was made with. summary: `verify --json` (units in the keys)."""

    params: FilterParams
    generation: int
    comparison: Comparison
    rows: list[Sample]  # the samples compared (those of the generation read at the start)
    passed: bool
    summary: dict[str, Any]


def _params(session: DeviceSession) -> tuple[FilterParams, int]:
    values = read_values(session)
    return params_of_device(values.bits, session.info), values.generation


def _stream(rows: list[Sample]) -> BoardStream:
    return BoardStream(
        sample_seq=np.array([r.sample_seq for r in rows], dtype=np.int64),
        sample_flags=np.array([r.sample_flags for r in rows], dtype=np.int64),
        gyro_raw_lsb=np.array([r.gyro_raw_lsb for r in rows], dtype=np.int64).reshape(-1, 3),
        accel_raw_lsb=np.array([r.accel_raw_lsb for r in rows], dtype=np.int64).reshape(-1, 3),
        temp_raw_lsb=np.array([r.temp_raw_lsb for r in rows], dtype=np.int64),
        pitch_deg=np.array([r.pitch_deg for r in rows], dtype=np.float64),
        roll_deg=np.array([r.roll_deg for r in rows], dtype=np.float64),
    )


def verify(
    req: VerifyRequest,
    progress: ProgressFn = ignore_progress,
    cancel: Cancel | None = None,
    *,
    tap: StreamSink | None = None,
) -> Verification:
    """Stream, compare, judge. Cancelling stops the stream it started and writes nothing. tap: a watcher of the
    stream (a live view). Raises UsageError, DeviceError/PortError or CancelledError."""
    if not req.tolerance_deg > 0:
        raise UsageError(f"--tolerance must be positive, got {req.tolerance_deg}")
    cancel = cancel or Cancel()
    sink = StreamCollector()
    progress(Step("connect", f"connecting to {req.port}", 0.0))

    def on_stream(item: Received) -> None:
        sink(item)
        if tap is not None:
            tap(item)

    with DeviceSession(req.port, on_stream=on_stream) as session:
        params, generation = _params(session)
        uid = session.info.device_uid.hex()

        def tick(span_s: float) -> None:
            cancel.check("nothing was written; the stream was stopped")
            fraction = min(1.0, span_s / req.duration_s) * 0.9
            progress(Step("stream", "", fraction, {"device_s": span_s, "duration_s": req.duration_s}))

        with sample_stream(session):
            sink.wait_for_span(session, req.duration_s, tick)
        with sink.lock:
            rows = list(sink.samples)
    # only samples computed with the parameters read above count; a change during the run ends the check
    changed = next((i for i, r in enumerate(rows) if r.param_generation != generation), None)
    if changed == 0:
        raise UsageError(f"the board's parameters changed (generation {generation}) before the first sample")
    used = rows if changed is None else rows[:changed]
    progress(Step("compare", f"running the host chain on {len(used):,} samples", 0.95))
    result = compare(_stream(used), params)
    ok = result.passed(req.tolerance_deg)
    summary = {
        "port": req.port,
        "device_uid": uid,
        "generation": generation,
        "parameters": {
            "cf_b": params.b,
            "fusion": params.fusion,
            "cf_ki": params.cf_ki,
            "gyro_median_len": params.gyro_median_len,
            "gyro_avg_len": params.gyro_avg_len,
            "accel_median_len": params.accel_median_len,
            "accel_avg_len": params.accel_avg_len,
            "gyro_bias_dps": list(params.gyro_bias_dps),
            "accel_offset_g": list(params.accel_offset_g),
        },
        "samples": result.samples,
        "compared": result.compared,
        "stretches": result.stretches,
        "warmup_samples": warmup(params),
        "samples_after_a_parameter_change": len(rows) - len(used),
        "max_pitch_err_deg": result.max_pitch_err_deg,
        "max_roll_err_deg": result.max_roll_err_deg,
        "tolerance_deg": req.tolerance_deg,
        "passed": ok,
    }
    progress(Step("done", "PASS" if ok else "FAIL", 1.0))
    return Verification(params, generation, result, used, ok, summary)
