"""The convert workflow: a capture as a ROS 2 bag, a ROS 1 bag, CSV or Parquet, for the tools users have.

Every format carries the same measurements (convert/imu.py): SI units, the device's clock, the calibration
applied or not as asked, REP-145 covariances from the calibration record's noise where it has them.
Nothing is written until the capture has been read and the output can be made; a bag is written into a
temporary name beside its target and renamed when complete, so a failure leaves no half-written output.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hilstation.bench.progress import ProgressFn, Step, ignore_progress
from hilstation.calib.record_check import record_parameters
from hilstation.calib.record_model import CalibrationRecord
from hilstation.convert.imu import Calibration, ImuSeries, device_stamps_ns, imu_series
from hilstation.convert.orientation import (
    Evaluated,
    attitude_sigmas,
    chain_of,
    evaluated_chains,
    made_by_start_chain,
    start_generation,
)
from hilstation.convert.ros_messages import imu_cdr, imu_ros1, temperature_cdr, temperature_ros1
from hilstation.errors import UsageError
from hilstation.filters.board import params_from_values
from hilstation.log import bags, layout, tables
from hilstation.log.reader import Capture, Damage, accept_damage, load_capture
from hilstation.records import default_record_path, read_record

FORMATS = {
    "ros2": "ROS 2 bag: a directory (metadata.yaml + MCAP, ros2 profile), sensor_msgs/msg/Imu",
    "ros1": "ROS 1 bag (.bag), sensor_msgs/Imu: Kalibr, allan_variance_ros, imu_utils",
    "csv": "CSV, one row per sample, SI units (pandas: read_csv(path, comment='#'))",
    "parquet": "Parquet (zstd), the same columns (pandas, pyarrow, polars)",
}


BAG_TOPICS = ("IMU", "temperature")  # a bag's topics: one message on each for every sample


@dataclass(frozen=True)
class ConvertRequest:
    """capture: a .mcap capture. to: one of FORMATS. out: the file (a directory for ros2). record: the
    calibration record for noise and, with calibrated, bias and offsets (None: calibration/<uid>.json if
    it exists). orientation: the board's pitch/roll as the orientation (yaw unknown), else none."""

    capture: Path
    to: str
    out: Path
    topic: str = "/imu/data"
    temp_topic: str = "/imu/temperature"  # sensor_msgs/Temperature beside the IMU topic, in the bags
    frame_id: str = "imu_link"
    record: Path | None = None
    calibrated: bool = False
    orientation: bool = True
    force: bool = False
    allow_damaged: bool = False  # go on with a capture some of whose data could not be read (DamagedCaptureError)


@dataclass(frozen=True)
class ConvertRun:
    """rows: the samples converted (a table's rows, each bag topic's messages); messages: what a bag holds in
    all (IMU and temperature: two a sample), 0 for a table."""

    out: Path
    rows: int
    messages: int
    bytes_written: int
    seconds: float
    about: dict[str, Any]
    damage: Damage = field(default_factory=Damage)  # what the capture's reading skipped (allowed by the request)


def _calibration(req: ConvertRequest, c: Capture) -> tuple[Calibration, str | None, CalibrationRecord]:
    """The record's calibration, its path (None: no record) and the record itself (an empty one without)."""
    path = req.record or default_record_path(str(c.device.get("device_uid", "unknown")))
    if not path.exists():
        if req.record is not None or req.calibrated:
            raise UsageError(f"no calibration record at {path}")
        return Calibration(), None, CalibrationRecord()
    record = read_record(path)
    params = record_parameters(record, source=str(path), required=False).values
    st = record.stationary
    gyro_sigma = None if st is None else _triple({a: g.sigma_dps for a, g in st.gyro.items()})
    accel_sigma = None if st is None else _triple({a: g.sigma_g for a, g in st.accel.items()})
    bias = _triple({a: params.get(f"gyro_bias_{a}_dps") for a in "xyz"})
    offset = _triple({a: params.get(f"accel_offset_{a}_g") for a in "xyz"})
    if req.calibrated and (bias is None or offset is None):
        raise UsageError(f"{path} holds no gyro bias and accelerometer offsets to apply: run calibrate first")
    # the record's thermal compensation as the board would run it (the schema's defaults for what it lacks)
    thermal = params_from_values(params, ts_s=0.01, gyro_lsb_per_dps=1.0, accel_lsb_per_g=1.0).thermal
    if req.calibrated and thermal.enable and not c.has_temperature:
        raise UsageError(
            f"{path} compensates the bias for temperature, but {c.path.name} carries no die temperature: "
            "convert without --calibrated, or with a record without thermal compensation"
        )
    cal = Calibration(
        gyro_bias_dps=bias or (0.0, 0.0, 0.0),
        accel_offset_g=offset or (0.0, 0.0, 0.0),
        applied=req.calibrated,
        gyro_sigma_dps=gyro_sigma,
        accel_sigma_g=accel_sigma,
        thermal=thermal,
    )
    return cal, str(path), record


def _triple(by_axis: Mapping[str, float | None]) -> tuple[float, float, float] | None:
    """by_axis's x, y, z as floats; None if any is missing."""
    x, y, z = (by_axis.get(a) for a in "xyz")
    return None if x is None or y is None or z is None else (float(x), float(y), float(z))


@dataclass(frozen=True)
class OrientationSource:
    """Which filter made the orientation and what its covariance came from: sigma (per sample, (N, 2) roll
    and pitch deg, NaN where unknown) and, for the output's metadata, a sentence and the unknown count."""

    sigma_deg: Any
    about: dict[str, Any]


def orientation_source(c: Capture, record: CalibrationRecord, record_path: str | None) -> OrientationSource:
    """The stationary sigmas of the filter chain that made each sample's pitch and roll: the capture-time
    parameters (its metadata's, while the generation stays the start's within the first boot), as the
    record's tuning measured that same chain; unknown (NaN) for other samples or a chain it did not measure."""
    s = c.samples
    params = c.parameters
    first = int(s["param_generation"][0]) if s.size else 0
    new_boot = (s["host_flags"] & layout.HOST_NEW_BOOT) != 0
    known = made_by_start_chain(s["param_generation"], new_boot, start_generation(params, first))
    chain = chain_of(params)
    sigma: Evaluated | None = None if chain is None else evaluated_chains(record.tuning).get(chain)
    about: dict[str, Any] = {"chain": None if chain is None else chain.label}
    if sigma is None:
        known[:] = False
        about["from"] = (
            "unknown: the capture's metadata has no filter parameters"
            if chain is None
            else "unknown: no calibration record"
            if record_path is None
            else f"unknown: {record_path}'s tuning did not measure this chain (tune a capture made with it)"
        )
    else:
        about |= {
            "from": f"{sigma.where} of {record_path}",
            "sigma_roll_deg": sigma.sigma_roll_deg,
            "sigma_pitch_deg": sigma.sigma_pitch_deg,
        }
    about["samples_unknown"] = int(s.size - np.count_nonzero(known))
    return OrientationSource(attitude_sigmas(known, sigma), about)


def series_of(c: Capture, cal: Calibration, *, orientation: bool, attitude_sigma_deg: Any = None) -> ImuSeries:
    """The capture's samples as SI measurements (convert/imu.py); attitude_sigma_deg: orientation_source's."""
    s = c.samples
    stamps = device_stamps_ns(s["device_time_us"], c.host_time_ns, (s["host_flags"] & layout.HOST_NEW_BOOT) != 0)
    return imu_series(
        s["gyro_raw_lsb"],
        s["accel_raw_lsb"],
        c.temp_degc,
        s["pitch_deg"],
        s["roll_deg"],
        stamps,
        s["sample_seq"],
        c.scale("gyro_lsb_per_dps"),
        c.scale("accel_lsb_per_g"),
        cal,
        orientation=orientation,
        attitude_sigma_deg=attitude_sigma_deg,
    )


def convert(req: ConvertRequest, progress: ProgressFn = ignore_progress) -> ConvertRun:
    """Write the capture in req.to's format at req.out. Raises UsageError (an unknown format, an output that
    exists without force, a record that cannot give what was asked)."""
    if req.to not in FORMATS:
        raise UsageError(f"unknown format {req.to!r}: one of {', '.join(FORMATS)}")
    if req.out.exists() and not req.force:
        raise UsageError(f"{req.out} exists: choose another name or pass --force")
    started = time.perf_counter()
    progress(Step("load", f"reading {req.capture}", 0.0))
    c = load_capture(req.capture, data_crc=True)
    accept_damage(req.capture, c.damage, allow_damaged=req.allow_damaged)
    cal, record, record_data = _calibration(req, c)
    source = orientation_source(c, record_data, record) if req.orientation else None
    series = series_of(
        c, cal, orientation=req.orientation, attitude_sigma_deg=None if source is None else source.sigma_deg
    )
    about = {
        "source": str(req.capture),
        "device": c.device,
        "samples": int(series.stamp_ns.size),
        "units": {"gyro": "rad/s", "accel": "m/s^2 (9.80665 per g)", "time": "ns, device clock"},
        "calibration_record": record,
        "calibration_applied": cal.applied,
        "gyro_bias_dps_subtracted": list(cal.gyro_bias_dps) if cal.applied else None,
        "accel_offset_g_subtracted": list(cal.accel_offset_g) if cal.applied else None,
        "thermal_compensation_applied": cal.applied and cal.thermal.enable,
        "orientation": "the board's pitch and roll, yaw unknown" if req.orientation else "none",
        "orientation_covariance": None if source is None else source.about,
        "truncated": c.truncated,
    }
    progress(Step("write", f"writing {req.out}", 0.2))
    tmp = req.out.with_name(f".{req.out.name}.partial")
    _remove(tmp)
    try:
        _write(req, series, about, tmp, progress)
        _remove(req.out)
        tmp.rename(req.out)
    finally:
        _remove(tmp)
    rows = int(series.stamp_ns.size)
    messages = rows * len(BAG_TOPICS) if req.to in ("ros1", "ros2") else 0
    progress(Step("done", f"{rows} samples", 1.0))
    return ConvertRun(req.out, rows, messages, _size(req.out), time.perf_counter() - started, about, c.damage)


def _write(req: ConvertRequest, s: ImuSeries, about: dict[str, Any], tmp: Path, progress: ProgressFn) -> None:
    def messages(done: int, of: int) -> None:
        progress(Step("write", f"{done} of {of} samples", 0.2 + 0.8 * done / max(of, 1), {"done": done, "of": of}))

    if req.to == "ros2":
        topics = [
            bags.Topic(req.topic, bags.IMU, imu_cdr(s, req.frame_id)),
            bags.Topic(req.temp_topic, bags.TEMPERATURE, temperature_cdr(s, req.frame_id)),
        ]
        bags.write_ros2(tmp, s.stamp_ns, topics, messages)
        # rosbags names the storage file after the directory: give it the final name's
        inner = tmp / f"{tmp.name}.mcap"
        if inner.exists():
            final = tmp / f"{req.out.name}.mcap"
            inner.rename(final)
            meta = tmp / "metadata.yaml"
            meta.write_text(meta.read_text().replace(inner.name, final.name))
    elif req.to == "ros1":
        topics = [
            bags.Topic(req.topic, bags.IMU, imu_ros1(s, req.frame_id)),
            bags.Topic(req.temp_topic, bags.TEMPERATURE, temperature_ros1(s, req.frame_id)),
        ]
        bags.write_ros1(tmp, s.stamp_ns, topics, messages)
    elif req.to == "csv":
        tables.write_csv(tmp, s, about)
    else:
        tables.write_parquet(tmp, s, about)


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()


def _size(path: Path) -> int:
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size
