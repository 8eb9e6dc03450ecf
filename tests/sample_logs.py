"""sample_logs/ for the tests: paths, and the original files of a converted recording, rebuilt from it.

A converted recording keeps every count and every row's own time (as the samples' log_time), and its
hilstation.source record names each original file with its header, row count and sha256. The two text
layouts of the public data sets (the MPU-6050 CSV, IMU-TK's `t x y z` files) can so be written again
exactly; `rebuild_sources` does it, and the sha256 tells whether they came out bit for bit.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from hilstation.log.reader import load_capture
from tests.conftest import ROOT

SAMPLE_LOGS = ROOT / "sample_logs"
PAPER_10MIN = SAMPLE_LOGS / "paper-10min.mcap"
PAPER_TUMBLE = SAMPLE_LOGS / "paper-tumble.mcap"
PAPER_FAULTS = SAMPLE_LOGS / "paper-faults.mcap"
MPU_10MIN = SAMPLE_LOGS / "mpu6050-10min.mcap"
XSENS = SAMPLE_LOGS / "xsens-multipos.mcap"

# the MPU-6050 columns as the data set's converter named them, and what each holds in a capture
_MPU_COLUMNS = {
    "gyro_x_lsb": ("gyro_raw_lsb", 0),
    "gyro_y_lsb": ("gyro_raw_lsb", 1),
    "gyro_z_lsb": ("gyro_raw_lsb", 2),
    "acc_x_lsb": ("accel_raw_lsb", 0),
    "acc_y_lsb": ("accel_raw_lsb", 1),
    "acc_z_lsb": ("accel_raw_lsb", 2),
    "temp_lsb": ("temp_raw_lsb", None),
}


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def rebuild_sources(capture: Path, root: Path) -> list[Path]:
    """Write the files the capture was converted from under root, at the paths its source record names."""
    c = load_capture(capture)
    source = c.meta("hilstation.source")
    t_s = c.host_time_ns.astype(np.float64) / 1e9  # each row's own time, kept as log_time
    written = []
    if source["format"] == "csv":
        (entry,) = source["files"]
        header = source["header"]
        lines = [",".join(header)]
        columns = []
        for name in header:
            if name == "t_host_s":
                columns.append([f"{t:.6f}" for t in t_s])
                continue
            field, axis = _MPU_COLUMNS[name]
            values = c.samples[field] if axis is None else c.samples[field][:, axis]
            columns.append([str(int(v)) for v in values])
        lines += [",".join(row) for row in zip(*columns, strict=True)]
        written.append(_write(root / entry["path"], "\n".join(lines) + "\n"))
    else:  # IMU-TK's `t x y z` pair, raw counts centred on 2^15
        offset = int(source["count_offset"])
        for entry in source["files"]:
            field = "accel_raw_lsb" if entry["sensor"] == "accel" else "gyro_raw_lsb"
            rows = np.column_stack([t_s, c.samples[field].astype(np.float64) + offset])
            text = "".join("".join(f"{v:16.7e}" for v in row) + "\n" for row in rows)
            written.append(_write(root / entry["path"], text))
    return written


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
