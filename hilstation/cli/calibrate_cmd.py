"""`hilstation calibrate`: gyro bias, noise, drift, Allan terms and accelerometer offsets from a capture.

  hilstation calibrate run.mcap                      stationary run, board level with +Z up
  hilstation calibrate run.mcap --up=-x              the axis that pointed up (= before a minus sign)
  hilstation calibrate tumble.mcap --tumble          six or more static poses: offsets, scales, misalignment
  hilstation calibrate warmup.mcap --thermal         also bias(T) and the accelerometer's reading(T) of a warm-up
  hilstation calibrate run.mcap --kalibr imu.yaml    also write Kalibr's noise model
  hilstation calibrate run.mcap --plot figures/      Allan deviation and drift figures (PNG)

The record (JSON, docs/calibration-record.md) goes to calibration/<device uid>.json unless --out says
otherwise; an existing record keeps what this run does not estimate.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hilstation.bench.calibrate import CalibrateRequest, calibrate, multi_position_lines, record_chain, thermal_lines
from hilstation.calib.gyro import bias_readings_text
from hilstation.calib.record import kalibr_yaml
from hilstation.cli.damaged import add_allow_damaged, say_damage
from hilstation.cli.outputs import is_stdout, require_file, write_text
from hilstation.cli.progress_line import StepLine
from hilstation.errors import UsageError

if TYPE_CHECKING:
    from hilstation.calib.accel import MultiPosition
    from hilstation.calib.calibrate import Stationary
    from hilstation.calib.record_sections import RunSource


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("capture", type=Path, help="a capture (.mcap)")
    parser.add_argument(
        "--up",
        default="+z",
        help="axis that pointed up in a stationary run: +z -z +x -x +y -y (write --up=-z for a negative axis) [+z]",
    )
    parser.add_argument("--tumble", action="store_true", help="a multi-position record: fit the accelerometer")
    parser.add_argument(
        "--thermal",
        action="store_true",
        help="a still warm-up (10 degC or more): also fit the gyro bias and the accelerometer reading against "
        "temperature, into the record's thermal section",
    )
    parser.add_argument(
        "--out", type=Path, help="calibration record to write, or - for stdout [calibration/<uid>.json]"
    )
    parser.add_argument("--kalibr", type=Path, help="also write Kalibr's imu.yaml here (- for stdout)")
    parser.add_argument("--json", action="store_true", help="print the record instead of the report")
    parser.add_argument(
        "--plot",
        type=Path,
        metavar="DIR",
        help="write the figures here, PNG and SVG: allan-gyro, allan-accel, fig4-rate, fig5-drift, fig6-angles "
        "(with --thermal, thermal-gyro and thermal-accel too)",
    )
    parser.add_argument("--progress", action="store_true", help="progress on stderr even when it is not a terminal")
    add_allow_damaged(parser)
    parser.set_defaults(run=run)


def _check_outputs(args: argparse.Namespace) -> None:
    if args.plot is not None and args.tumble:
        raise UsageError("--plot draws the stationary figures; a --tumble run has none")
    require_file(args.plot, "--plot", "the figures are PNG files in a directory")
    to_stdout = [name for name, on in (("--json", args.json), ("--out -", is_stdout(args.out))) if on]
    to_stdout += ["--kalibr -"] if is_stdout(args.kalibr) else []
    if len(to_stdout) > 1 and to_stdout != ["--json", "--out -"]:  # the record once is fine
        raise UsageError(f"{' and '.join(to_stdout)} would both write to standard output; give one a file")


def run(args: argparse.Namespace) -> int:
    _check_outputs(args)
    if args.kalibr is not None and args.tumble:
        raise UsageError("--kalibr needs a stationary run (noise terms), not --tumble")
    request = CalibrateRequest(
        capture=args.capture,
        up=args.up,
        tumble=args.tumble,
        thermal=args.thermal,
        out=args.out,
        write=not is_stdout(args.out),
        allow_damaged=args.allow_damaged,
    )
    line = StepLine("calibrate", always=args.progress)
    try:
        result = calibrate(request, line)
    finally:
        line.done()
    inputs, meta, st, mp, record = result.inputs, result.meta, result.stationary, result.multi_position, result.record
    say_damage(args.capture, result.damage)
    out: Path = result.record_path or args.out
    # stdout carries one output alone when one is asked for there; the report then goes to stderr
    report_to = sys.stderr if is_stdout(out) or is_stdout(args.kalibr) else sys.stdout
    with contextlib.redirect_stdout(report_to):
        if not args.json:
            _report(meta, st, mp, inputs.ts_s)
            for text in [] if result.thermal is None else thermal_lines(result.thermal):
                print(text)
    if args.json or is_stdout(out):
        print(json.dumps(record.to_json(), indent=1), flush=True)
    if args.kalibr is not None and st is not None:  # st: None for --tumble, refused with --kalibr above
        compensated = bool(record.parameters.get("thermal_enable"))
        write_text(args.kalibr, kalibr_yaml(st, rate_hz=1.0 / inputs.ts_s, thermal=compensated))
    written = [f"record written to {out}"] if not is_stdout(out) else []
    written += [f"Kalibr noise model to {args.kalibr}"] if args.kalibr and not is_stdout(args.kalibr) else []
    if written and not args.json:
        print("; ".join(written), file=report_to)
    if args.plot is not None and st is not None:  # st: None for --tumble, refused with --plot above
        from hilstation.plots.calibration import calibration_figures  # noqa: PLC0415 (Qt loads only for figures)

        params, label = record_chain(record, inputs)
        figures = calibration_figures(
            args.plot, st, inputs.gyro_counts, inputs.accel_counts, params, label, temp_degc=inputs.temp_degc
        )
        if result.thermal is not None and record.thermal is not None:  # this run's fit, as the record holds it
            from hilstation.plots.thermal import thermal_figures  # noqa: PLC0415 (Qt loads only for figures)

            figures += thermal_figures(args.plot, record.thermal)
        paths = [p for f in figures for p in (f.png, f.svg)]
        if not args.json:
            print("figures: " + ", ".join(str(p) for p in paths), file=report_to)
    return 0


# the gyro table's headings, each with its unit, and their widths in characters
_GYRO_COLUMNS = (
    ("bias deg/s (95%)", 22),
    ("bias LSB", 8),
    ("sigma deg/s", 11),
    ("drift raw deg", 13),
    ("drift -bias deg", 15),
    ("ARW deg/rt(h)", 13),
    ("BI deg/h", 11),
    ("RRW deg/h/rt(h)", 15),
)


def _fmt(value: float | None, spec: str, unit: str) -> str:
    return "not reached" if value is None else f"{value:{spec}} {unit}"


def _report(meta: RunSource, st: Stationary | None, mp: MultiPosition | None, ts_s: float) -> None:
    print(
        f"{meta.capture}: {meta.board} uid {meta.device_uid}, {meta.samples} samples at "
        f"{1 / ts_s:g} Hz, {meta.lost_samples} lost"
    )
    if meta.truncated:
        print(f"  NOTE: {meta.truncated}")
    if st is not None:
        parts = f" in {len(st.used)} still stretches" if len(st.used) > 1 else ""
        print(f"stationary: {st.duration_s:.1f} s used{parts}")
        for e in st.excluded:
            print(f"  excluded {e.interval.start * ts_s:.1f}-{e.interval.stop * ts_s:.1f} s: {e.reason}")
        print("  gyro  " + "  ".join(f"{h:<{w}}" for h, w in _GYRO_COLUMNS).rstrip())
        for g in st.gyro:
            cells = (
                f"{g.bias_dps:+.5f} +- {g.bias_ci95_dps:.5f}",
                f"{g.bias_lsb:+9.3f}",
                f"{g.sigma_dps:.5f}",
                f"{g.drift_deg:+8.2f}",
                f"{g.drift_after_bias_deg:+8.3f}",
                _fmt(g.arw_deg_per_sqrt_h, ".4f", ""),
                _fmt(g.bias_instability_deg_per_h, ".3f", ""),
                _fmt(g.rrw_deg_per_h_per_sqrt_h, ".3f", ""),
            )
            row = "  ".join(f"{cell.strip():<{w}}" for cell, (_, w) in zip(cells, _GYRO_COLUMNS, strict=True))
            print(f"    {g.axis}   {row.rstrip()}")
        print(
            "    (bias interval: the mean's spread over the noise models the Allan curve allows, "
            "docs/calibration-statistics.md; "
            f"sigma/sqrt(N): +- {st.gyro[0].bias_ci95_naive_dps:.5f} on x)"
        )
        print(f"    (it assumes of the slow noise: {bias_readings_text(st.gyro)})")
        print("  accel         sigma g      VRW m/s/rt(h)   single-position offset g")
        for a, off in zip(st.accel, st.accel_offsets.offset_g, strict=True):
            print(f"    {a.axis}   {a.sigma_g:.5f}      {_fmt(a.vrw_mps_per_sqrt_h, '.4f', ''):<12}    {off:+.5f}")
        print(f"    offsets {st.accel_offsets.note} (--up {st.accel_offsets.up})")
        pitch, roll = st.accel_pitch_sigma_deg, st.accel_roll_sigma_deg
        print(f"  accelerometer pitch sigma {pitch:.4f} deg, roll sigma {roll:.4f} deg")
        if st.temperature is not None:
            t = st.temperature
            slope = (
                ""
                if t.slope_dps_per_degc is None or t.slope_ci95_dps_per_degc is None
                else "; slope deg/s/degC "
                + " ".join(
                    f"{v:+.2e} +- {h:.1e}" for v, h in zip(t.slope_dps_per_degc, t.slope_ci95_dps_per_degc, strict=True)
                )
            )
            print(f"  temperature {t.range_degc[0]:.2f} .. {t.range_degc[1]:.2f} degC{slope} ({t.note})")
        for name in ("Q", "K", "R"):
            notes = {g.fit.terms[name].note for g in st.gyro if g.fit.terms[name].value is None}
            if notes:
                print(f"  gyro {name}: {'; '.join(sorted(notes))}")
    if mp is not None:
        print(
            f"multi-position: {mp.poses} static poses; residual |a| - 1 g: rms {mp.residual_rms_mg:.3f} mg, "
            f"max {mp.residual_max_mg:.3f} mg (before: rms {mp.residual_before_rms_mg:.1f} mg)"
        )
        for line in multi_position_lines(mp):
            print("  " + line)
