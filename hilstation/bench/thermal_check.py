"""The thermal-check workflow: what a board's thermal compensation leaves on a run it was not fitted on.

A capture of a still warm-up (or cooling) is run through the board's own chain, with the parameters the board ran
(the capture's header) or a record's, once as it is and once with the compensation left out; the still samples'
rates and readings are binned by die temperature (calib/thermal_check.py). With the board's own parameters the
board's streamed angles are compared with the chain's (verify/replay.py): agreement says the figures are the
board's own output, not only what the host thinks it computes."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from hilstation.bench.calibrate import load_inputs
from hilstation.bench.progress import ProgressFn, Step, ignore_progress
from hilstation.calib.calibrate import still_segments
from hilstation.calib.record_check import record_parameters
from hilstation.calib.thermal_check import ThermalCheck, check
from hilstation.errors import UsageError
from hilstation.filters import run_chain
from hilstation.filters.board import params_from_values
from hilstation.filters.params import FilterParams, ThermalParams
from hilstation.log import layout
from hilstation.log.reader import Damage, accept_damage, load_capture
from hilstation.protocol.messages import SampleFlag
from hilstation.records import read_record
from hilstation.verify.replay import BoardStream, compare


@dataclass(frozen=True)
class ThermalCheckRequest:
    """capture: a still run with the die temperature moving. record: the calibration record whose compensation
    to check (None: what the board ran, from the capture's header)."""

    capture: Path
    record: Path | None = None
    allow_damaged: bool = False


@dataclass(frozen=True)
class ThermalCheckRun:
    """The compensation checked (and where it came from), the check, the samples of the capture it used (up to
    its first parameter change or restart) and, for the board's own parameters, how far the board's streamed
    angles were from the chain's (deg; None with a record's)."""

    capture: Path
    source: str
    thermal: ThermalParams
    check: ThermalCheck
    samples_used: int
    samples: int
    board_agreement_deg: float | None
    damage: Damage = field(default_factory=Damage)


def _first_stretch(generation: npt.NDArray[np.integer], host_flags: npt.NDArray[np.integer], new_boot: int) -> int:
    """The samples before the first parameter change or board restart (a capture's params hold there)."""
    changed = np.flatnonzero((generation[1:] != generation[0]) | ((host_flags[1:] & new_boot) != 0))
    return int(changed[0]) + 1 if changed.size else int(generation.shape[0])


def thermal_check(req: ThermalCheckRequest, progress: ProgressFn = ignore_progress) -> ThermalCheckRun:
    """Raises UsageError for a capture without temperature, a compensation that is off, a run outside its range."""
    progress(Step("load", f"loading {req.capture}", 0.0))
    c = load_capture(req.capture, data_crc=True)
    accept_damage(req.capture, c.damage, allow_damaged=req.allow_damaged)
    if not c.has_temperature or c.samples.size == 0:
        raise UsageError(f"{req.capture} carries no die temperature (or no samples): nothing to check against")
    values = {k: v for k, v in c.parameters.items() if not k.startswith("_")}
    source = f"the parameters the board ran ({req.capture.name}'s header)"
    if req.record is not None:
        values.update(record_parameters(read_record(req.record), source=str(req.record)).values)
        source = f"{req.record}'s parameters"
    params = params_from_values(
        values,
        ts_s=c.sample_period_s,
        gyro_lsb_per_dps=c.scale("gyro_lsb_per_dps"),
        accel_lsb_per_g=c.scale("accel_lsb_per_g"),
        temp_lsb_per_degc=c.scale("temp_lsb_per_degc"),
        temp_offset_degc=c.temp_offset_degc,
    )
    th = params.thermal
    if not th.enable:
        raise UsageError(f"{source} leave thermal compensation off: push a thermal calibration first")
    s = c.samples
    n = _first_stretch(s["param_generation"], s["host_flags"], layout.HOST_NEW_BOOT)
    s = s[:n]
    progress(Step("chain", f"{n:,} samples through the board's chain, with and without compensation", 0.3))
    gyro, accel, temp = s["gyro_raw_lsb"], s["accel_raw_lsb"], s["temp_raw_lsb"]
    compensated = run_chain(params, gyro, accel, temp)
    plain = run_chain(dataclasses.replace(params, thermal=ThermalParams()), gyro, accel, temp)
    agreement = None if req.record is not None else _agreement(s, params)
    inputs, _, _ = load_inputs(req.capture, allow_damaged=True)  # the motion test of calibrate, on these rows
    still = np.zeros(c.samples.size, dtype=np.bool_)
    for interval in still_segments(inputs)[0]:
        still[interval.start : interval.stop] = True
    progress(Step("bins", "binning by die temperature", 0.8))
    try:
        result = check(
            c.temp_degc[:n],
            plain.rate_dps,
            compensated.rate_dps,
            plain.accel_g,
            compensated.accel_g,
            t_min_degc=th.t_min_c,
            t_max_degc=th.t_max_c,
            ts_s=c.sample_period_s,
            still=still[:n],
        )
    except ValueError as exc:
        raise UsageError(f"{req.capture}: {exc}") from None
    progress(Step("done", "checked", 1.0))
    return ThermalCheckRun(req.capture, source, th, result, n, int(c.samples.size), agreement, c.damage)


def _agreement(s: npt.NDArray[np.void], params: FilterParams) -> float:
    """The largest difference between the board's streamed pitch/roll and the chain's replay (deg)."""
    stream = BoardStream(
        s["sample_seq"].astype(np.int64),
        (s["sample_flags"] & int(SampleFlag.FILTER_RESET)).astype(np.int64),
        s["gyro_raw_lsb"].astype(np.int64),
        s["accel_raw_lsb"].astype(np.int64),
        s["temp_raw_lsb"].astype(np.int64),
        s["pitch_deg"].astype(np.float64),
        s["roll_deg"].astype(np.float64),
    )
    cmp = compare(stream, params)
    return max(cmp.max_pitch_err_deg, cmp.max_roll_err_deg)


def check_lines(run: ThermalCheckRun) -> list[str]:
    """The check as both UIs show it: the range and bins, per sensor and axis the p-p without and with the
    compensation and what is left, and whether the board's own output agrees."""
    th, ck = run.thermal, run.check
    lines = [
        f"thermal check of {run.capture}: {run.source}, T_ref {th.t_ref_c:.1f} degC, calibrated "
        f"{th.t_min_c:.2f} .. {th.t_max_c:.2f} degC",
        f"  {ck.samples:,} still samples of {run.samples_used:,} in {ck.bins} bins of 1 degC from "
        f"{ck.t_lo_degc:.1f} to {ck.t_hi_degc:.1f} degC ({', '.join(ck.directions)})",
    ]
    for name, unit, axes in (("gyro", "deg/s", ck.gyro), ("accel", "g", ck.accel)):
        lines.append(f"  {name:<6} {'raw p-p ' + unit:>16}  {'compensated p-p ' + unit:>24}  left %")
        lines += [f"    {a.axis}   {a.raw_p2p:16.5f}  {a.compensated_p2p:24.5f}  {100 * a.fraction:6.1f}" for a in axes]
    if run.samples_used < run.samples:
        lines.append(f"  (the first {run.samples_used:,} samples: the parameters changed or the board restarted then)")
    if run.board_agreement_deg is not None:
        lines.append(
            f"  the board's own angles agree with this chain to {run.board_agreement_deg:.2g} deg: these are the "
            "board's figures"
            if run.board_agreement_deg <= 1e-3
            else f"  WARNING: the board's angles differ from this chain by up to {run.board_agreement_deg:.3g} deg: "
            "the board did not run these parameters"
        )
    return lines
