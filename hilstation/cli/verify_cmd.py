"""`hilstation verify`: does the board run the filter chain the host predicts, with its live parameters?

  hilstation verify --port /dev/ttyACM0                 60 s of samples
  hilstation verify --port P --duration 10s --tolerance 1e-3

Streams raw samples with the board's own filtered pitch and roll, reads the board's live parameters, runs
the host chain (hilstation.filters) on the raw samples and reports the largest difference. The host joins
the stream mid-run: it warms its pre-filters up on the first samples and starts its complementary filter
from the board's own angle, then computes every later step itself (docs/filter-chain.md). Exit 0 when the
largest difference is within the tolerance, 1 when it is not.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from hilstation.device import DeviceSession
from hilstation.device.collect import StreamCollector
from hilstation.device.params import read_values, sample_stream
from hilstation.durations import parse_duration_s
from hilstation.errors import UsageError
from hilstation.filters import FilterParams
from hilstation.filters.board import params_from_board
from hilstation.protocol.messages import Sample
from hilstation.verify.replay import DEFAULT_TOLERANCE_DEG, BoardStream, Comparison, compare, warmup


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True, help="serial port, pty path, socket://HOST:PORT or sim://?OPTIONS")
    parser.add_argument("--duration", default="60s", help="device time to stream (e.g. 10s, 5m) [60s]")
    parser.add_argument(
        "--tolerance",
        type=float,
        default=DEFAULT_TOLERANCE_DEG,
        help=f"largest allowed difference in degrees [{DEFAULT_TOLERANCE_DEG:g}]",
    )
    parser.add_argument("--json", action="store_true", help="print the result as one JSON object")
    parser.set_defaults(run=run)


def _params(session: DeviceSession) -> tuple[FilterParams, int]:
    values = read_values(session)
    info = session.info
    params = params_from_board(
        values.bits,
        ts_s=info.sample_period_us / 1e6,
        gyro_lsb_per_dps=info.gyro_lsb_per_dps,
        accel_lsb_per_g=info.accel_lsb_per_g,
    )
    return params, values.generation


def _stream(rows: list[Sample]) -> BoardStream:
    return BoardStream(
        sample_seq=np.array([r.sample_seq for r in rows], dtype=np.int64),
        sample_flags=np.array([r.sample_flags for r in rows], dtype=np.int64),
        gyro_raw_lsb=np.array([r.gyro_raw_lsb for r in rows], dtype=np.int64).reshape(-1, 3),
        accel_raw_lsb=np.array([r.accel_raw_lsb for r in rows], dtype=np.int64).reshape(-1, 3),
        pitch_deg=np.array([r.pitch_deg for r in rows], dtype=np.float64),
        roll_deg=np.array([r.roll_deg for r in rows], dtype=np.float64),
    )


def run(args: argparse.Namespace) -> int:
    duration_s = parse_duration_s(args.duration)
    if not args.tolerance > 0:
        raise UsageError(f"--tolerance must be positive, got {args.tolerance}")
    sink = StreamCollector()
    with DeviceSession(args.port, on_stream=sink) as session:
        params, generation = _params(session)
        with sample_stream(session):
            sink.wait_for_span(session, duration_s)
        with sink.lock:
            rows = list(sink.samples)
    # only samples computed with the parameters read above count; a change during the run ends the check
    changed = next((i for i, r in enumerate(rows) if r.param_generation != generation), None)
    if changed == 0:
        raise UsageError(f"the board's parameters changed (generation {generation}) before the first sample")
    used = rows if changed is None else rows[:changed]
    result = compare(_stream(used), params)
    ok = result.passed(args.tolerance)
    info = session.info
    summary = _summary(args, params, generation, result, ok, len(rows) - len(used), info.device_uid.hex())
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        _report(summary, params, result, used)
    return 0 if ok else 1


def _summary(  # noqa: PLR0917
    args: argparse.Namespace,
    params: FilterParams,
    generation: int,
    result: Comparison,
    ok: bool,
    after_change: int,
    uid: str,
) -> dict[str, Any]:
    return {
        "port": args.port,
        "device_uid": uid,
        "generation": generation,
        "parameters": {
            "cf_b": params.b,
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
        "samples_after_a_parameter_change": after_change,
        "max_pitch_err_deg": result.max_pitch_err_deg,
        "max_roll_err_deg": result.max_roll_err_deg,
        "tolerance_deg": args.tolerance,
        "passed": ok,
    }


def _report(summary: dict[str, Any], params: FilterParams, result: Comparison, rows: list[Sample]) -> None:
    print(
        f"board {summary['device_uid']} on {summary['port']}: generation {summary['generation']}, b {params.b:.6g}, "
        f"windows gyro {params.gyro_median_len}/{params.gyro_avg_len} accel "
        f"{params.accel_median_len}/{params.accel_avg_len}"
    )
    print(
        f"  {result.samples} samples, {result.compared} compared in {result.stretches} stretch(es) after a "
        f"{summary['warmup_samples']}-sample warm-up each"
    )
    if summary["samples_after_a_parameter_change"]:
        print(f"  {summary['samples_after_a_parameter_change']} samples after a parameter change were not compared")
    if result.compared == 0:
        print("FAIL: nothing could be compared (too few contiguous samples)")
        return
    worst = rows[result.worst_index]
    print(
        f"  largest difference board - host: pitch {result.max_pitch_err_deg:.2e} deg, roll "
        f"{result.max_roll_err_deg:.2e} deg (worst at sample {worst.sample_seq}: board pitch {worst.pitch_deg:.5f}, "
        f"host {result.host_pitch_deg[result.worst_index]:.5f})"
    )
    verdict = "PASS" if summary["passed"] else "FAIL"
    relation = "within" if summary["passed"] else "beyond"
    print(f"{verdict}: {result.max_err_deg:.2e} deg is {relation} the tolerance {summary['tolerance_deg']:g} deg")
