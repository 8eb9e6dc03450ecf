"""Writing IMU series as tables: CSV (any tool) and Parquet (pandas, pyarrow, polars; an optional
dependency: pip install 'hilstation[parquet]').

One row per sample; the columns carry their units in their names, and a table says in its header (CSV:
`#` comment lines; Parquet: the schema's metadata, key "hilstation") where it came from and whether the
calibration was applied.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy.typing as npt

from hilstation.convert.imu import ImuSeries
from hilstation.errors import UsageError

COLUMNS = (
    ("stamp_ns", "device clock, ns since the Unix epoch"),
    ("time_s", "since the first sample"),
    ("sample_seq", "the board's sample counter"),
    ("gyro_x_rad_s", ""),
    ("gyro_y_rad_s", ""),
    ("gyro_z_rad_s", ""),
    ("accel_x_m_s2", "specific force"),
    ("accel_y_m_s2", ""),
    ("accel_z_m_s2", ""),
    ("temp_degc", "die temperature"),
    ("board_roll_rad", "the board's filter, if kept"),
    ("board_pitch_rad", ""),
)


def columns(s: ImuSeries) -> dict[str, npt.NDArray[Any]]:
    """The table's columns, name -> (N,) array."""
    cols: dict[str, npt.NDArray[Any]] = {"stamp_ns": s.stamp_ns, "time_s": s.time_s, "sample_seq": s.sample_seq}
    for i, axis in enumerate("xyz"):
        cols[f"gyro_{axis}_rad_s"] = s.gyro_rad_s[:, i]
    for i, axis in enumerate("xyz"):
        cols[f"accel_{axis}_m_s2"] = s.accel_m_s2[:, i]
    cols["temp_degc"] = s.temp_degc
    if s.roll_pitch_rad is not None:
        cols["board_roll_rad"] = s.roll_pitch_rad[:, 0]
        cols["board_pitch_rad"] = s.roll_pitch_rad[:, 1]
    return cols


def write_csv(path: Path, s: ImuSeries, about: dict[str, Any]) -> None:
    """A CSV with `#` lines of JSON about the source first (pandas: read_csv(path, comment='#'))."""
    cols = columns(s)
    names = list(cols)
    ints = {"stamp_ns", "sample_seq"}
    formats = ["%d" if n in ints else "%.9g" for n in names]
    header = "\n".join(f"# {line}" for line in json.dumps(about, indent=1).splitlines())
    with path.open("w", encoding="utf-8", newline="\n") as f:
        f.write(header + "\n")
        f.write(",".join(names) + "\n")
        block = 100_000  # rows per formatting pass: a day's table is never made whole as text
        for start in range(0, s.stamp_ns.size, block):
            parts = [cols[n][start : start + block] for n in names]
            rows = zip(*(p.tolist() for p in parts), strict=True)
            f.writelines(",".join(fmt % v for fmt, v in zip(formats, row, strict=True)) + "\n" for row in rows)


def write_parquet(path: Path, s: ImuSeries, about: dict[str, Any]) -> None:
    """A Parquet file (zstd), about in its schema's metadata under "hilstation" (JSON)."""
    try:
        import pyarrow as pa  # noqa: PLC0415 (optional: only this format needs it)
        import pyarrow.parquet as pq  # noqa: PLC0415
    except ImportError:
        raise UsageError("Parquet needs pyarrow: pip install 'hilstation[parquet]'") from None
    cols = columns(s)
    table = pa.table({name: pa.array(values) for name, values in cols.items()})
    table = table.replace_schema_metadata({"hilstation": json.dumps(about)})
    pq.write_table(table, path, compression="zstd")
