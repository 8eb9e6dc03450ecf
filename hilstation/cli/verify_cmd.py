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
from typing import TYPE_CHECKING, Any

from hilstation.bench.verify import DEFAULT_TOLERANCE_DEG, VerifyRequest, verify
from hilstation.durations import parse_duration_s

if TYPE_CHECKING:
    from hilstation.filters import FilterParams
    from hilstation.protocol.messages import Sample
    from hilstation.verify.replay import Comparison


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


def run(args: argparse.Namespace) -> int:
    request = VerifyRequest(port=args.port, duration_s=parse_duration_s(args.duration), tolerance_deg=args.tolerance)
    done = verify(request)
    if args.json:
        print(json.dumps(done.summary, indent=1))
    else:
        _report(done.summary, done.params, done.comparison, done.rows)
    return 0 if done.passed else 1


def _fusion(params: FilterParams) -> str:
    return f"fusion 1 (bias integrator, ki {params.cf_ki:.6g}), " if params.fusion else ""


def _report(summary: dict[str, Any], params: FilterParams, result: Comparison, rows: list[Sample]) -> None:
    print(
        f"board {summary['device_uid']} on {summary['port']}: generation {summary['generation']}, b {params.b:.6g}, "
        f"{_fusion(params)}windows gyro {params.gyro_median_len}/{params.gyro_avg_len} accel "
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
