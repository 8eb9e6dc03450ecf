"""What a capture holds, for `hilstation info` (and anything else that wants the figures, not the samples).

A capture that finished has an MCAP summary section (channels, message counts, where the metadata is) and a
hilstation.summary record (its end, loss, device time): those, the metadata and the few event messages are
all that is read, so a day-long file answers in milliseconds without loading 8.6 million samples. A file
without them (killed, imported) is loaded (load_capture) and its figures are computed from the samples.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader

from hilstation.log import layout
from hilstation.log.reader import Capture, decode_meta, load_capture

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
    """Everything `info` prints, as plain data; from the summary when the capture finished."""
    fast = _from_summary(path)
    return fast if fast is not None else summarise(load_capture(path))


def summarise(c: Capture) -> dict[str, Any]:
    """Everything `info` prints, as plain data."""
    s = c.samples
    n = int(s.size)
    span_s = c.device_span_s
    lost = c.lost_before
    period = c.sample_period_s
    outages = [e for e in c.events if e.get("kind") == "outage_end"]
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
        "outages": [{"outage_s": e.get("outage_s"), "port": e.get("port")} for e in outages],
        "restarts": sum(1 for e in c.events if e.get("kind") == "device_restart"),
        "parameters": params,
        "channels": c.channels,
        "summary": c.meta(layout.META_SUMMARY) or None,
        "truncated": c.truncated,
    }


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
            events = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=[layout.EVENT_TOPIC])]
    except Exception:
        return None
    stats = summary.statistics.channel_message_counts
    counts = {ch.topic: stats[cid] for cid, ch in summary.channels.items() if stats.get(cid, 0) > 0}
    device = meta[layout.META_DEVICE]
    n = int(counts.get(layout.SAMPLE_TOPIC, 0))
    gaps = [e for e in events if isinstance(e, dict) and e.get("kind") == "gap" and not e.get("at_end")]
    period_us = device.get("sample_period_us", 10_000)
    if isinstance(period_us, bool) or not isinstance(period_us, int | float) or not period_us > 0:
        return None  # a damaged record: the full load says what is wrong with it
    period_s = float(period_us) / 1e6
    try:
        lost = sum(int(e.get("lost", 0)) for e in gaps)
        # the recorder's run time: exact across a board restart, where the samples' own clocks leave a period out
        duration_s = float(end.get("device_s", 0.0)) if n else 0.0
    except (TypeError, ValueError):
        return None  # damaged figures in the summary or an event: the full load counts from the samples
    span_s = duration_s - period_s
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
        "largest_gap": max((int(e.get("lost", 0)) for e in gaps), default=0),
        "outages": [
            {"outage_s": e.get("outage_s"), "port": e.get("port")}
            for e in events
            if isinstance(e, dict) and e.get("kind") == "outage_end"
        ],
        "restarts": sum(1 for e in events if isinstance(e, dict) and e.get("kind") == "device_restart"),
        "parameters": params,
        "channels": counts,
        "summary": end,
        "truncated": None,
    }
