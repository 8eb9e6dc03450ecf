"""The calibrate workflow: a capture in, the estimates and an updated calibration record out.

Stationary: gyro bias (with its Allan-model interval), noise, drift, Allan terms, accelerometer noise and
single-position offsets, pitch/roll noise, temperature; with thermal, also the warm-up's thermal fit (the gyro's
bias and the accelerometer's reading against temperature). Tumble: the multi-position accelerometer fit. The
record (docs/calibration-record.md) keeps what this run does not estimate.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hilstation import __version__
from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress
from hilstation.calib.accel import CalibrationRefused, MultiPosition
from hilstation.calib.calibrate import Inputs, Stationary, stationary, thermal, tumble
from hilstation.calib.record import multi_record, parameters_from, stationary_record, thermal_record
from hilstation.calib.record_format import RECORD_VERSION
from hilstation.calib.record_model import CalibrationRecord
from hilstation.calib.record_sections import RunSource
from hilstation.calib.stationary import join
from hilstation.calib.thermal import NO_TEMPERATURE, ThermalFit
from hilstation.calib.thermal_params import at_ref, thermal_parameters
from hilstation.errors import UsageError
from hilstation.filters import FilterParams
from hilstation.filters.board import params_from_values
from hilstation.log.reader import Damage, accept_damage, load_capture
from hilstation.protocol import SCHEMA_HASH
from hilstation.records import default_record_path, read_record, write_record


@dataclass(frozen=True)
class CalibrateRequest:
    """capture: a .mcap. up: the axis that pointed up in a stationary run (+z -z +x -x +y -y). tumble: a
    multi-position run. thermal: also the thermal fit of a stationary warm-up (its own section of the record).
    out: the record to update (None: calibration/<device uid>.json). write: False to build the record without
    writing it (a UI that shows or prints it instead)."""

    capture: Path
    up: str = "+z"
    tumble: bool = False
    thermal: bool = False
    out: Path | None = None
    write: bool = True
    allow_damaged: bool = False  # go on with a capture some of whose data could not be read (DamagedCaptureError)


@dataclass(frozen=True)
class CalibrationRun:
    """The estimates of one run. meta: the capture they came from, as the record's sections say it."""

    inputs: Inputs
    meta: RunSource
    stationary: Stationary | None
    multi_position: MultiPosition | None
    record: CalibrationRecord
    record_path: Path | None  # where the record was written (None when write was False)
    damage: Damage = field(default_factory=Damage)  # what the capture's reading skipped (allowed by the request)
    thermal: ThermalFit | None = None  # the thermal fit, when the request asked for it


def load_inputs(path: Path, *, allow_damaged: bool = False) -> tuple[Inputs, RunSource, Damage]:
    """The calibration inputs of a capture (deg/s, g, degC, s), what the record says of their source and what the
    reading skipped (DamagedCaptureError for a skip without allow_damaged)."""
    c = load_capture(path, data_crc=True)
    accept_damage(path, c.damage, allow_damaged=allow_damaged)
    if c.samples.size == 0:
        raise UsageError(f"{path} holds no samples")
    device = c.device
    temp = c.temp_degc if c.meta("hilstation.source").get("temperature", True) else None
    inputs = Inputs(  # the counts, copied out of the samples so that the capture can be let go
        gyro_counts=c.samples["gyro_raw_lsb"].copy(),
        accel_counts=c.samples["accel_raw_lsb"].copy(),
        temp_degc=temp,
        ts_s=c.sample_period_s,
        gyro_lsb_per_dps=c.scale("gyro_lsb_per_dps"),
        accel_lsb_per_g=c.scale("accel_lsb_per_g"),
    )
    meta = RunSource(
        device_uid=device.get("device_uid", "unknown"),
        board=device.get("board_name", "?"),
        capture=str(path),
        samples=int(c.samples.size),
        lost_samples=c.lost_samples,
        truncated=c.truncated,
    )
    return inputs, meta, c.damage


def merge_record(
    out: Path | None,
    meta: RunSource,
    st: Stationary | None,
    mp: MultiPosition | None,
    th: ThermalFit | None = None,
    *,
    up: str = "+z",
    used_temp_degc: npt.NDArray[np.float64] | None = None,
) -> CalibrationRecord:
    """The record at out (none: a new one) updated with this run's results (a thermal section only from a run
    that fitted one: an earlier one is kept otherwise). A thermal fit that is enough turns the board's
    compensation on in the parameters (thermal_parameters); a run without one, on a board whose record has it
    on, moves the bias and offsets it measured at used_temp_degc (the temperatures of the samples they are
    means of) to T_ref (thermal_params.at_ref)."""
    record = CalibrationRecord() if out is None else read_record(out, missing_ok=True)
    record = dataclasses.replace(
        record,
        version=RECORD_VERSION,
        device_uid=meta.device_uid,
        board=meta.board,
        updated_utc=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        hilstation=__version__,
        parameter_schema_hash=SCHEMA_HASH,
    )
    params: dict[str, float] = {}
    if st is not None:
        params.update({k: v for k, v in parameters_from(st, None).items() if k.startswith("gyro")})
        if record.multi_position is None:
            params.update({k: v for k, v in parameters_from(st, None).items() if k.startswith("accel")})
        record = dataclasses.replace(record, stationary=stationary_record(st, meta))
    if mp is not None:
        params.update({k: v for k, v in parameters_from(None, mp).items() if k.startswith("accel")})
        record = dataclasses.replace(record, multi_position=multi_record(mp, meta))
    if th is not None:
        record = dataclasses.replace(record, thermal=thermal_record(th))
        if th.enough:
            tp = thermal_parameters(th, up=up)
            if record.multi_position is not None:  # a tumble's offsets (and scale) are better than one pose's
                tp = {k: v for k, v in tp.items() if not k.startswith("accel_offset")}
            params.update(tp)
    elif used_temp_degc is not None and params:
        current = params_from_values(record.parameters, ts_s=0.01, gyro_lsb_per_dps=1.0, accel_lsb_per_g=1.0).thermal
        params, _ = at_ref(params, current, used_temp_degc)
    return record.with_parameters(params)


def calibrate(
    req: CalibrateRequest, progress: ProgressFn = ignore_progress, cancel: Cancel | None = None
) -> CalibrationRun:
    """Load, estimate, merge and (with write) write the record atomically. Cancelling before the write leaves
    the record as it was. Raises UsageError for a capture that cannot be calibrated (the reason in the message)."""
    cancel = cancel or Cancel()
    if req.thermal and req.tumble:
        raise UsageError("--thermal fits a still warm-up run; a --tumble run moves between poses")
    progress(Step("load", f"loading {req.capture}", 0.0))
    inputs, meta, damage = load_inputs(req.capture, allow_damaged=req.allow_damaged)
    if req.thermal and inputs.temp_degc is None:
        raise CalibrationRefused(f"{req.capture}: {NO_TEMPERATURE}")
    cancel.check("nothing was written")
    kind = "multi-position fit" if req.tumble else "stationary estimates (Allan deviation of six axes)"
    progress(Step("estimate", f"{meta.samples:,} samples: {kind}", 0.2, {"samples": meta.samples}))
    st = None if req.tumble else stationary(inputs, up=req.up)
    mp = tumble(inputs) if req.tumble else None
    th = None
    if st is not None and req.thermal:
        progress(Step("thermal", "thermal fit: bins, order, intervals", 0.8))
        th = thermal(inputs, st)
    cancel.check("nothing was written")
    out = (req.out or default_record_path(str(meta.device_uid))) if req.write else None
    used_temp = None
    if inputs.temp_degc is not None:  # the temperatures the bias and offsets are means over
        used_temp = inputs.temp_degc if st is None else join(inputs.temp_degc, [(i.start, i.stop) for i in st.used])
    record = merge_record(out, meta, st, mp, th, up=req.up, used_temp_degc=used_temp)
    if out is not None:
        progress(Step("write", f"writing {out}", 0.95))
        write_record(out, record)
    progress(Step("done", "calibrated", 1.0))
    return CalibrationRun(inputs, meta, st, mp, record, out, damage, th)


def multi_position_lines(mp: MultiPosition) -> list[str]:
    """The multi-position fit per axis with standard errors, and what the poses could not determine: the
    lines both UIs show."""

    def angle(i: int) -> str:
        if mp.misalignment_deg is None or mp.misalignment_se_deg is None:
            return "misalignment not determined"
        return f"misalignment {mp.misalignment_deg[i]:+.4f} +- {mp.misalignment_se_deg[i]:.4f} deg"

    lines = [
        f"  {axis}  offset {mp.offset_g[i]:+.5f} +- {mp.offset_se_g[i]:.5f} g   "
        f"scale error {mp.scale_error[i]:+.5f} +- {mp.scale_se[i]:.5f}   {angle(i)}"
        for i, axis in enumerate("xyz")
    ]
    lines.append(f"  (+- one standard error; condition number of the fit {mp.condition:.3g})")
    return lines + [f"  NOTE: {n}" for n in mp.notes]


def _thermal_columns(unit: str) -> tuple[tuple[str, int], ...]:
    """The thermal table's headings, each with its unit (the sensor's: deg/s or g), and their widths."""
    return (
        ("order", 5),
        (f"at T_ref {unit} (95%)", 20),
        (f"c1 {unit}/degC (95%)", 21),
        (f"c2 {unit}/degC^2 (95%)", 21),
        (f"c3 {unit}/degC^3 (95%)", 21),
        (f"residual rms/max {unit}", 22),
        ("max/p-p %", 9),
        (f"gap (max) {unit}", 9),
    )


def thermal_lines(th: ThermalFit) -> list[str]:
    """The thermal fit as a short table per sensor and axis (order, the midline at T_ref and the coefficients with
    their 95% half-widths, what the fit leaves: rms and max of the bins' residuals, the max as % of the raw bins'
    peak-to-peak, the heating-cooling gap), then the notes: the lines both UIs show."""
    span = f"{th.t_min_degc:.1f} .. {th.t_max_degc:.1f} degC ({th.range_degc:.1f} degC), T_ref {th.t_ref_degc:.1f} degC"
    enough = "enough" if th.enough else "NOT enough (see the notes)"
    lines = [
        f"thermal: {span}, {th.samples:,} still samples in {len(th.bins.n)} bins, fastest ramp "
        f"{th.ramp_max_degc_per_min:.2f} degC/min: {enough}"
    ]
    for name, sensor in (("gyro", th.gyro), ("accel", th.accel)):
        columns = _thermal_columns(sensor.unit)
        lines.append(f"  {name:<8}" + "  ".join(f"{h:<{w}}" for h, w in columns).rstrip())
        for a in sensor.axes:
            coeffs = [
                f"{c:+.3e} +- {h:.1e}" if k < a.order else "-"
                for k, (c, h) in enumerate(zip(a.coeffs, a.coeffs_ci95, strict=True))
            ]
            gap = "-" if a.gap is None or a.gap_max is None else f"{a.gap:+.2e} ({a.gap_max:.1e})"
            cells = (
                str(a.order),
                f"{a.at_ref:+.5f} +- {a.at_ref_ci95:.1e}",
                *coeffs,
                f"{a.residual_rms:.2e} / {a.residual_max:.2e}",
                f"{a.left_fraction * 100:.1f}",
                gap,
            )
            row = "  ".join(f"{cell:<{w}}" for cell, (_, w) in zip(cells, columns, strict=True))
            lines.append(f"    {a.axis:<6}{row.rstrip()}")
    lines.append("  (the midline of heating and cooling; residuals: the bins' means less it; gap: heating - cooling)")
    if th.enough:
        lines.append(
            "  the record's parameters turn the board's compensation on (thermal_enable 1, the coefficients, the bias "
            "and offsets at T_ref): push them"
        )
    else:
        lines.append("  the record's parameters are left as they were: the run is not enough to compensate with")
    return lines + [f"  NOTE: {n}" for n in th.notes]


TUNED = ("cf_b", "gyro_median_len", "gyro_avg_len", "accel_median_len", "accel_avg_len")


def record_chain(record: CalibrationRecord, inputs: Inputs) -> tuple[FilterParams, str]:
    """The filter chain a record's parameters make (the schema's defaults for what it does not hold) at the
    capture's rate and scales, and a label saying whose it is: the record's tuned values or the paper's."""
    values = record.parameters
    params = params_from_values(
        values, ts_s=inputs.ts_s, gyro_lsb_per_dps=inputs.gyro_lsb_per_dps, accel_lsb_per_g=inputs.accel_lsb_per_g
    )
    windows = f"{params.gyro_median_len}/{params.gyro_avg_len}/{params.accel_median_len}/{params.accel_avg_len}"
    whose = "the record's tuned chain" if any(k in values for k in TUNED) else "the paper's chain (not tuned)"
    fusion = f" ki {params.cf_ki:g}" if params.fusion == 1 else ""
    return params, f"{whose}, b {params.b:.3f}{fusion}, windows {windows}, the record's bias and offsets"
