"""What a capture holds, for `hilstation info` (and anything else that wants the figures, not the samples).

A capture that finished has an MCAP summary section (channels, message counts, where the metadata is) and a
hilstation.summary record (its end, loss, device time): those, the metadata and the few event messages are
all that is read, so a day-long file answers in milliseconds without loading 8.6 million samples. A file
without them (killed, imported) is loaded (load_capture) and its figures are computed from the samples.

Every chunk is read and checked against its CRC first (verify_capture: 35 ms an hour, docs/log-format.md), and
the summary section against the footer's CRC: a file damaged since it was written is loaded and its figures
counted from what can be read, with what was skipped ("skipped", "damage"), never the summary's "complete".
"""

from __future__ import annotations

import dataclasses
import struct
import zlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader

from hilstation.log import layout
from hilstation.log.capture_events import (
    CaptureEvent,
    CaptureStop,
    DeviceRestart,
    Gap,
    OutageEnd,
    OutageStart,
    ThermalRange,
    UnknownEvent,
    parse_event,
)
from hilstation.log.reader import Capture, decode_meta, load_capture, open_capture, verify_capture
from hilstation.protocol.messages import SampleFlag
from hilstation.user_files import try_json

_DEVICE_KEYS = (
    "board_name",
    "device_uid",
    "fw_major",
    "fw_minor",
    "fw_patch",
    "proto_major",
    "proto_minor",
    "gyro_part",
    "accel_part",
    "sample_period_us",
    "gyro_lsb_per_dps",
    "accel_lsb_per_g",
    "capabilities",
)


def capture_info(path: Path) -> dict[str, Any]:
    """Everything `info` prints, as plain data; from the summary when the capture finished and every chunk and
    the summary pass their CRCs. "skipped": what could not be read (None: nothing); "damage": the counts."""
    damage = verify_capture(path)
    notes = []
    fast = None
    if not damage.skipped:
        if _summary_intact(path):
            fast = _from_summary(path)
        else:
            notes.append("the summary section fails its CRC: the figures are counted from the samples")
    skipped = damage.describe() or None
    if fast is not None and fast["samples"] != damage.samples_read:
        # an intact summary counting other samples than the chunks hold: a record the walk passed over as
        # another kind (a chunk whose opcode was damaged in a file without a data section CRC)
        skipped = (
            f"the summary counts {fast['samples']} samples, the chunks hold {damage.samples_read}: "
            f"{fast['samples'] - damage.samples_read} samples skipped (in records that cannot be read)"
        )
        fast = None
    info = fast if fast is not None else summarise(load_capture(path))
    if notes:
        info["truncated"] = "; ".join([*([info["truncated"]] if info["truncated"] else []), *notes])
    return info | {"skipped": skipped, "damage": dataclasses.asdict(damage)}


def outages_of(events: Sequence[CaptureEvent], period_s: float) -> list[dict[str, Any]]:
    """Each outage (an outage_end event): outage_s in the host's wall time, as the recorder measured it, and
    device_s in the board's own time, as every other figure is: the samples it did not send meanwhile (the gap
    that follows the outage, lost x period), None when the board restarted meanwhile (a new clock) or no gap
    follows. An accelerated capture's 5 s unplug is 5 s of device time and a fraction of a second of wall time."""
    out = []
    last_seq = None  # the last sample before the outage (its outage_start)
    for i, e in enumerate(events):
        if isinstance(e, OutageStart):
            last_seq = e.last_seq
        if not isinstance(e, OutageEnd):
            continue
        device_s = None
        for after in events[i + 1 :]:
            if isinstance(after, Gap) and not after.at_end:
                device_s = _outage_gap_s(after, last_seq, period_s)
                break
            if isinstance(after, DeviceRestart | OutageStart | OutageEnd | CaptureStop):
                break
        out.append({"outage_s": e.outage_s, "device_s": device_s, "port": e.port})
    return out


def _outage_gap_s(gap: Gap, last_seq: int | None, period_s: float) -> float | None:
    """The samples a gap event lost, in seconds, when it is the gap of the first sample after an outage (it
    follows last_seq, the outage's last sample; any gap when that is unknown); else None."""
    if gap.lost < 0:
        return None
    if last_seq is not None and (gap.before_seq - gap.lost - 1) % (1 << 32) != last_seq:
        return None
    return gap.lost * period_s


def thermal_of(events: Sequence[CaptureEvent], out_of_cal: int) -> dict[str, Any]:
    """The board's runs outside its thermal calibration: the samples flagged THERMAL_CLIPPED and each entry and
    exit (sample_seq, outside, temp_c)."""
    changes = [
        {"sample_seq": e.sample_seq, "outside": e.outside, "temp_c": e.temp_c}
        for e in events
        if isinstance(e, ThermalRange)
    ]
    return {"out_of_cal_samples": out_of_cal, "range_changes": changes}


def _summary_intact(path: Path) -> bool:
    """Whether the footer's summary CRC (MCAP: the summary section and the footer's fields before it) holds; True
    for a file without a footer or a CRC (0), which the summary reader then judges."""
    with open_capture(path) as f:
        f.seek(0, 2)
        size = f.tell()
        footer = size - 8 - 9 - 20  # magic, the footer's opcode and length, its fields
        if footer <= 0:
            return True
        f.seek(footer)
        tail = f.read(9 + 20)
        if len(tail) != 29 or tail[0] != 0x02:
            return True
        summary_start, _offsets, crc = struct.unpack_from("<QQI", tail, 9)
        if crc == 0 or summary_start == 0 or summary_start > footer:
            return True
        f.seek(summary_start)
        summary = f.read(footer - summary_start)
    return bool(zlib.crc32(tail[:-4], zlib.crc32(summary)) == crc)


def summarise(c: Capture) -> dict[str, Any]:
    """Everything `info` prints, as plain data."""
    s = c.samples
    n = int(s.size)
    span_s = c.device_span_s
    lost = c.lost_before
    period = c.sample_period_s
    params = {k: v for k, v in c.parameters.items() if not k.startswith("_")}
    return {
        "file": str(c.path),
        "capture": c.meta(layout.META_CAPTURE),
        "source": c.meta(layout.META_SOURCE) or None,
        "device": {k: c.device.get(k) for k in _DEVICE_KEYS},
        "samples": n,
        "duration_s": span_s + period if n else 0.0,
        "rate_hz": (n + int(lost.sum()) - 1) / span_s if span_s else 0.0,
        "lost_samples": int(lost.sum()),
        "gaps": int(np.count_nonzero(lost)),
        "largest_gap": int(lost.max()) if n else 0,
        "outages": outages_of(c.events, period),
        "restarts": sum(1 for e in c.events if isinstance(e, DeviceRestart)),
        "thermal": thermal_of(
            c.events, int(np.count_nonzero(s["sample_flags"] & int(SampleFlag.THERMAL_CLIPPED))) if n else 0
        ),
        "parameters": params,
        "channels": c.channels,
        "summary": c.meta(layout.META_SUMMARY) or None,
        "truncated": c.truncated,
    }


def _count(value: object) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else None


def _from_summary(path: Path) -> dict[str, Any] | None:
    """The figures from a finished capture's summary section and records; None when it has none or they
    cannot be read (then the samples decide, with load_capture's checks and messages)."""
    try:
        with Path(path).open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return None
            meta = {m.name: decode_meta(dict(m.metadata)) for m in reader.iter_metadata()}
            end = meta.get(layout.META_SUMMARY)
            if not isinstance(end, dict) or layout.META_DEVICE not in meta:
                return None
            # file order: each event where the recorder wrote it (a gap after the outage it follows)
            messages = reader.iter_messages(topics=[layout.EVENT_TOPIC], log_time_order=False)
            stored = [(try_json(m.data), m.log_time) for _, _, m in messages]
            events = [parse_event(e, host_time_ns=t) for e, t in stored if isinstance(e, dict)]
    except Exception:
        return None
    stats = summary.statistics.channel_message_counts
    counts = {ch.topic: stats[cid] for cid, ch in summary.channels.items() if stats.get(cid, 0) > 0}
    device = meta[layout.META_DEVICE]
    n = int(counts.get(layout.SAMPLE_TOPIC, 0))
    if any(isinstance(e, UnknownEvent) and e.damaged for e in events):
        return None  # an event whose fields are damaged: the full load counts from the samples
    gaps = [e for e in events if isinstance(e, Gap) and not e.at_end]
    period_us = device.get("sample_period_us", 10_000)
    if isinstance(period_us, bool) or not isinstance(period_us, int | float) or not period_us > 0:
        return None  # a damaged record: the full load says what is wrong with it
    period_s = float(period_us) / 1e6
    try:
        lost = sum(e.lost for e in gaps)
        # the recorder's run time: exact across a board restart, where the samples' own clocks leave a period out
        duration_s = float(end.get("device_s", 0.0)) if n else 0.0
    except (TypeError, ValueError):
        return None  # damaged figures in the summary or an event: the full load counts from the samples
    span_s = duration_s - period_s
    # 0 in a capture made before they were counted: a board without thermal compensation flags none
    out_of_cal = _count(end.get("out_of_cal_samples", 0))
    if out_of_cal is None:
        return None  # a damaged figure: the full load counts from the samples
    params = {k: v for k, v in meta.get(layout.META_PARAMETERS, {}).items() if not k.startswith("_")}
    return {
        "file": str(path),
        "capture": meta.get(layout.META_CAPTURE, {}),
        "source": meta.get(layout.META_SOURCE) or None,
        "device": {k: device.get(k) for k in _DEVICE_KEYS},
        "samples": n,
        "duration_s": duration_s,
        "rate_hz": (n + lost - 1) / span_s if span_s > 0 else 0.0,
        "lost_samples": lost,
        "gaps": len(gaps),
        "largest_gap": max((e.lost for e in gaps), default=0),
        "outages": outages_of(events, period_s),
        "restarts": sum(1 for e in events if isinstance(e, DeviceRestart)),
        "thermal": thermal_of(events, out_of_cal),
        "parameters": params,
        "channels": counts,
        "summary": end,
        "truncated": None,
    }
