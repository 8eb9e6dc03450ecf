"""The probe workflow: is the board alive, who is it, what does it run, and how does it look right now.

Reads every parameter (as the board describes it, so a board with parameters this host does not know shows
them too), streams for a stretch of device time and summarises it: rate, loss, link errors, means and
sigmas in deg/s, g, degC and deg.
"""

from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from hilstation.bench.progress import Cancel, ProgressFn, Step, ignore_progress
from hilstation.device import DeviceError, DeviceSession
from hilstation.device.collect import StreamCollector
from hilstation.device.params import describe_table
from hilstation.protocol import PARAMS_BY_ID, from_bits
from hilstation.protocol.messages import (
    Capability,
    SensorPart,
    StreamMask,
    StreamStart,
    StreamStop,
)
from hilstation.transport import PortError

STREAMS = int(StreamMask.SAMPLE | StreamMask.STATUS)  # what a probe watches: the samples and the 1 Hz status


@dataclass(frozen=True)
class ProbeRequest:
    port: str
    duration_s: float = 5.0  # device time to stream


@dataclass(frozen=True)
class ProbeResult:
    """device: who the board is. parameters: one dict per parameter as the board describes it. stream: the
    summary of the streamed stretch (units in the keys). wall_s: how long the probe took."""

    device: dict[str, Any]
    parameters: list[dict[str, Any]]
    stream: dict[str, Any]
    wall_s: float


def describe_parameters(session: DeviceSession) -> list[dict[str, Any]]:
    out = []
    for p in describe_table(session):  # a board whose table contradicts its param_count is refused there
        d, v, ptype = p.description, p.value, p.type
        known = PARAMS_BY_ID.get(d.param_id)
        out.append(
            {
                "id": d.param_id,
                "name": d.name,
                "unit": d.unit,
                "value": from_bits(ptype, v.value_bits),
                "default": from_bits(ptype, d.default_bits),
                "differs_from_flash": bool(v.value_flags & 2),
                "known_to_host": known is not None and known.name == d.name,
            }
        )
    return out


def stream_summary(session: DeviceSession, c: StreamCollector) -> dict[str, Any]:
    info = session.info
    with c.lock:
        samples = list(c.samples)
        status = c.statuses[-1] if c.statuses else None
    seqs = np.array([s.sample_seq for s in samples], dtype=np.int64)
    gyro = np.array([s.gyro_raw_lsb for s in samples], dtype=np.float64) / info.gyro_lsb_per_dps
    accel = np.array([s.accel_raw_lsb for s in samples], dtype=np.float64) / info.accel_lsb_per_g
    # the session refused a DEVICE_INFO whose scales are not scales: every division here is by a plausible one
    has_temp = bool(info.capabilities & Capability.TEMPERATURE)  # else the samples carry no temperature
    temp = np.array([s.temp_raw_lsb for s in samples], dtype=np.float64) / (info.temp_lsb_per_degc if has_temp else 1)
    temp += info.temp_offset_degc
    pitch = np.array([s.pitch_deg for s in samples], dtype=np.float64)
    roll = np.array([s.roll_deg for s in samples], dtype=np.float64)
    span = (samples[-1].device_time_us - samples[0].device_time_us) / 1e6 if len(samples) > 1 else 0.0
    lost = int(np.sum(np.maximum(np.diff(seqs) - 1, 0))) if len(seqs) > 1 else 0
    stats = session.stats
    return {
        "samples": len(samples),
        "device_span_s": span,
        "rate_hz": (len(samples) + lost - 1) / span if span else 0.0,
        "lost_samples": lost,
        "link_errors": stats.errors,
        "lead_in_bytes": stats.lead_in_bytes,
        "device_dropped": None if status is None else status.samples_dropped,
        "gyro_mean_dps": gyro.mean(axis=0).tolist(),
        "gyro_sigma_dps": gyro.std(axis=0).tolist(),
        "accel_mean_g": accel.mean(axis=0).tolist(),
        "accel_sigma_g": accel.std(axis=0).tolist(),
        "temp_degc": [float(temp.min()), float(temp.max())] if has_temp else None,
        "pitch_deg": [float(pitch.mean()), float(pitch.std())],
        "roll_deg": [float(roll.mean()), float(roll.std())],
    }


def device_summary(info: Any) -> dict[str, Any]:
    caps = [c.name.lower() for c in Capability if c.name and info.capabilities & c]
    return {
        "board": info.board_name,
        "uid": info.device_uid.hex(),
        "firmware": f"{info.fw_major}.{info.fw_minor}.{info.fw_patch}",
        "protocol": f"{info.proto_major}.{info.proto_minor}",
        "boot_id": f"0x{info.boot_id:08X}" if info.boot_id else None,  # None: a 1.0 board names no boot
        "uptime_s": info.uptime_ms / 1000 if info.boot_id else None,
        "gyro": SensorPart(info.gyro_part).name if info.gyro_part in iter(SensorPart) else str(info.gyro_part),
        "accel": SensorPart(info.accel_part).name if info.accel_part in iter(SensorPart) else str(info.accel_part),
        "sample_rate_hz": 1e6 / info.sample_period_us,
        "schema_hash": f"0x{info.schema_hash:08X}",
        "capabilities": caps,
    }


def probe(req: ProbeRequest, progress: ProgressFn = ignore_progress, cancel: Cancel | None = None) -> ProbeResult:
    """Connect, describe, stream, summarise. Cancelling stops the stream. Raises DeviceError/PortError or
    CancelledError."""
    cancel = cancel or Cancel()
    collector = StreamCollector()
    started = time.monotonic()
    progress(Step("connect", f"connecting to {req.port}", 0.0))
    with DeviceSession(req.port, on_stream=collector) as session:
        params = describe_parameters(session)
        session.request(StreamStart(streams=STREAMS))

        def tick(span_s: float) -> None:
            cancel.check("the stream was stopped")
            fraction = min(1.0, span_s / req.duration_s)
            progress(Step("stream", "", fraction, {"device_s": span_s, "duration_s": req.duration_s}))

        try:
            collector.wait_for_span(session, req.duration_s, tick)
        except BaseException:
            with contextlib.suppress(DeviceError, PortError):  # the first error is the one to report
                if session.alive:
                    session.request(StreamStop(streams=STREAMS), retries=0)
            raise
        session.request(StreamStop(streams=STREAMS))
        summary = stream_summary(session, collector)
        device = device_summary(session.info)
    return ProbeResult(device, params, summary, time.monotonic() - started)
