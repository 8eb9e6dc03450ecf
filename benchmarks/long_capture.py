"""Long stationary captures for the scale benchmarks: the paper board's sensors (the simulator's `paper`
profile), written as `hilstation capture` writes them (a STATUS record and a chunk per second, the summary
at the end), without a protocol in between: an hour takes about 10 s to make, a day about 4 minutes.

Made once and kept in benchmarks/.cache (keyed by hours, seed and the capture format), since a day-long
file takes minutes to make and the benchmarks measure reading it, not making it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hilstation.log import layout
from hilstation.log.writer import CaptureWriter
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator

CACHE = Path(__file__).resolve().parent / ".cache"
RATE_HZ = 100
PERIOD_US = 10_000
BLOCK = 360_000  # samples made at a time: an hour, about 60 MB of simulator arrays


def cached(hours: float, seed: int = 1) -> Path:
    """The capture of `hours` hours (made now if not in the cache)."""
    path = CACHE / f"paper-{hours:g}h-seed{seed}-v{layout.FORMAT_VERSION}.mcap"
    if not path.exists():
        CACHE.mkdir(exist_ok=True)
        partial = path.with_suffix(".partial")
        make(partial, hours, seed)
        partial.replace(path)
    return path


def make(path: Path, hours: float, seed: int = 1) -> int:
    """Write a stationary capture of `hours` hours at 100 Hz to path; returns the number of samples."""
    n = round(hours * 3600 * RATE_HZ)
    sim = SensorSimulator(load_profile("paper"), seed=seed, orientation="+z", divider=10, gyro_dlpf_cfg=3)
    with CaptureWriter(path, overwrite=True, flush_interval_s=None) as w:
        w.metadata(
            layout.META_CAPTURE,
            {
                "format_version": layout.FORMAT_VERSION,
                "started_utc": "2026-01-01T00:00:00Z",
                "port": "benchmark",
                "label": f"paper {hours:g} h",
                "notes": "",
                "duration_s": n / RATE_HZ,
            },
        )
        w.metadata(
            layout.META_DEVICE,
            {
                "board_name": "benchmark",
                "device_uid": f"bench{seed:027d}",
                "fw_major": 0,
                "fw_minor": 0,
                "fw_patch": 0,
                "proto_major": 1,
                "proto_minor": 0,
                "sample_period_us": PERIOD_US,
                "gyro_lsb_per_dps": 14.375,
                "accel_lsb_per_g": 256.0,
                "temp_lsb_per_degc": 280.0,
                "temp_offset_degc": 82.142857,
            },
        )
        w.metadata(layout.META_PARAMETERS, {})
        done = 0
        while done < n:
            count = min(BLOCK, n - done)
            block = sim.next_block(count)
            gyro, accel = block.gyro_raw_lsb.tolist(), block.accel_raw_lsb.tolist()
            temp = block.temp_raw_lsb.tolist()
            for j in range(count):
                i = done + j
                t_us = i * PERIOD_US
                payload = layout.pack_sample_cdr(
                    t_us, i, 0, 0, tuple(gyro[j]), tuple(accel[j]), temp[j], 0, math.nan, math.nan
                )
                w.sample(payload, host_time_ns=t_us * 1000, device_time_us=t_us, seq=i)
                if i % RATE_HZ == RATE_HZ - 1:  # a STATUS record and a chunk each second, as a capture writes
                    status = {"uptime_ms": t_us // 1000, "samples_dropped": 0}
                    w.json(layout.STATUS_TOPIC, status, host_time_ns=t_us * 1000)
                    w.flush()
            done += count
        w.metadata(
            layout.META_SUMMARY,
            {
                "reason": "complete",
                "samples": n,
                "lost": 0,
                "gaps": 0,
                "restarts": 0,
                "duplicates": 0,
                "outages": 0,
                "device_s": n / RATE_HZ,
                "wall_s": 0.0,
                "device_dropped": 0,
                "lost_at_end": 0,
            },
        )
    return int(np.int64(n))
