#!/usr/bin/env python3
"""Load time of a one-hour 100 Hz capture: hilstation's loader against iterating with the mcap library.

Both are measured in the same run on the same file; the figure that matters is the ratio (medians of
several runs; this machine is shared and noisy). Two layouts of the same samples: a capture in real time
closes a chunk every second (3,600 small chunks an hour), one at speed=max closes them by volume (about
a hundred).

    .venv/bin/python benchmarks/bench_load.py [--quick] [--repeats N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hilstation.log import layout
from hilstation.log.reader import load_capture
from hilstation.log.writer import CaptureWriter


def make_file(path: Path, n: int, *, real_time: bool = True) -> None:
    """n samples with a STATUS every 100; real_time: a chunk a second, as a capture in real time writes them
    (else by volume, as one at speed=max)."""
    rng = np.random.default_rng(1)
    gyro = rng.integers(-3, 4, (n, 3))
    accel = np.add(rng.integers(-8, 9, (n, 3)), [0, 0, 256])
    with CaptureWriter(path, flush_interval_s=1.0 if real_time else None) as w:
        w.metadata(layout.META_CAPTURE, {"format_version": layout.FORMAT_VERSION})
        w.metadata(
            layout.META_DEVICE,
            {
                "gyro_lsb_per_dps": 14.375,
                "accel_lsb_per_g": 256.0,
                "temp_lsb_per_degc": 280.0,
                "sample_period_us": 10000,
            },
        )
        for i in range(n):
            g = (int(gyro[i, 0]), int(gyro[i, 1]), int(gyro[i, 2]))
            a = (int(accel[i, 0]), int(accel[i, 1]), int(accel[i, 2]))
            w.sample(
                layout.pack_sample_cdr(i * 10_000, i, 0, 0, g, a, -13200, 0, 0.0, 0.0),
                host_time_ns=i * 10_000_000,
                device_time_us=i * 10_000,
                seq=i,
            )
            if i % 100 == 99:  # one STATUS a second, and in real time one chunk
                w.json(layout.STATUS_TOPIC, {"uptime_ms": i * 10}, host_time_ns=i * 10_000_000)
                if real_time:
                    w.flush()
                else:
                    w.flush_if_due()


def with_hilstation(path: Path) -> int:
    return int(load_capture(path).samples.size)


def with_mcap(path: Path) -> int:
    """Iterate the sample messages with the mcap library and decode each into a numpy row."""
    out = np.empty(400_000, dtype=layout.SAMPLE_DTYPE)
    n = 0
    with path.open("rb") as f:
        for _, _, message in make_reader(f).iter_messages(topics=[layout.SAMPLE_TOPIC], log_time_order=False):
            out[n] = np.frombuffer(message.data, dtype=layout.SAMPLE_DTYPE)[0]
            n += 1
    return n


def with_mcap_iterate_only(path: Path) -> int:
    n = 0
    with path.open("rb") as f:
        for _ in make_reader(f).iter_messages(topics=[layout.SAMPLE_TOPIC], log_time_order=False):
            n += 1
    return n


def median_time(fn: object, path: Path, repeats: int) -> tuple[float, int]:
    times = []
    count = 0
    for _ in range(repeats):
        start = time.perf_counter()
        count = fn(path)  # type: ignore[operator]
        times.append(time.perf_counter() - start)
    return statistics.median(times), count


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="six minutes of samples instead of an hour")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    n = 36_000 if args.quick else 360_000
    print(f"{n} samples ({n / 360_000:.2f} h at 100 Hz); medians of {args.repeats} runs")
    for real_time, name in ((True, "in real time, a chunk a second"), (False, "at speed=max, chunks by volume")):
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "hour.mcap"
            make_file(path, n, real_time=real_time)
            size_mb = path.stat().st_size / 1e6
            ours, n1 = median_time(with_hilstation, path, args.repeats)
            iterate, n2 = median_time(with_mcap_iterate_only, path, args.repeats)
            decode, n3 = median_time(with_mcap, path, max(1, args.repeats // 2))
        assert n1 == n2 == n3 == n, (n1, n2, n3)
        print(f"capture {name}: {size_mb:.1f} MB")
        print(f"  hilstation load_capture             {ours:8.3f} s")
        print(f"  mcap iter_messages (iterate only)   {iterate:8.3f} s   ratio {iterate / ours:5.1f}x")
        print(f"  mcap iter_messages + numpy decode   {decode:8.3f} s   ratio {decode / ours:5.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
