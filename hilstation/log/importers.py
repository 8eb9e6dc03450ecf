"""Reading other tools' logs into arrays a capture can hold (raw integer counts plus their scales).

Two layouts are understood: CSV with a header of named columns (one row per sample), and the
whitespace-separated `t x y z` pairs of files IMU-TK uses (one file per sensor). A preset names the
scales of a known recording; every choice made in the conversion is returned, to be stored in the
capture's hilstation.source record.
"""

from __future__ import annotations

import csv
import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from hilstation.errors import UsageError

IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class ImportedData:
    """Samples as counts, with the scales that turn them into units."""

    gyro_raw_lsb: IntArray  # (N, 3)
    accel_raw_lsb: IntArray  # (N, 3)
    temp_raw_lsb: IntArray | None  # (N,) or None when the source has no temperature
    sample_period_us: int
    gyro_lsb_per_dps: float
    accel_lsb_per_g: float
    temp_lsb_per_degc: float = 1.0
    temp_offset_degc: float = 0.0
    source: dict[str, Any] = field(default_factory=dict)
    # the source's own time of each row (its logger's receive time), ns; None when it has no time column
    source_time_ns: IntArray | None = None


def _time_ns(t_s: npt.NDArray[np.float64]) -> IntArray | None:
    """A time column in seconds as integer nanoseconds, kept only if it is usable as a timeline."""
    if t_s.size == 0 or not np.all(np.isfinite(t_s)) or np.any(np.diff(t_s) < 0) or t_s.min() < 0:
        return None
    return np.rint(t_s * 1e9).astype(np.int64)


@dataclass(frozen=True)
class Preset:
    """Scales and conventions of a known kind of recording."""

    name: str
    description: str
    gyro_lsb_per_dps: float | None
    accel_lsb_per_g: float | None
    temp_lsb_per_degc: float = 1.0
    temp_offset_degc: float = 0.0
    count_offset: int = 0  # subtracted from every count (unsigned sensors centred on 2^15)


PRESETS = {
    "generic": Preset(
        "generic",
        "scales from the command line (--gyro-lsb-per-dps, --accel-lsb-per-g, --temp-lsb-per-degc, --temp-offset-degc)",
        None,
        None,
    ),
    "mpu6050": Preset(
        "mpu6050",
        "InvenSense MPU-6050 at +-250 deg/s and +-8 g: gyro 131 LSB/(deg/s), accel 4096 LSB/g, "
        "temp degC = LSB/340 + 36.53 (MPU-6000/6050 register map, TEMP_OUT)",
        131.0,
        4096.0,
        340.0,
        36.53,
    ),
    "itg3200-adxl345": Preset(
        "itg3200-adxl345",
        "the reference board: ITG-3200 gyro 14.375 LSB/(deg/s), temp 280 LSB/degC with -13200 LSB at 35 degC; "
        "ADXL345 full resolution 256 LSB/g (datasheets)",
        14.375,
        256.0,
        280.0,
        35.0 + 13200.0 / 280.0,
    ),
    "xsens-imutk": Preset(
        "xsens-imutk",
        "Xsens raw 16-bit counts as in IMU-TK's test data (zero near 32768): counts are offset by 32768; the "
        "accelerometer scale is estimated from the initial static interval (|a| = 1 g), the gyro scale is "
        "unknown and left at 1 LSB/(deg/s): the data is meant for a multi-position accelerometer fit",
        None,
        None,
        count_offset=32768,
    ),
}

_AXES = "xyz"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _find_columns(header: list[str], prefix_pattern: str) -> list[int] | None:
    found = []
    for axis in _AXES:
        pattern = re.compile(rf"^{prefix_pattern}[_. ]?{axis}(\b|_|$)", re.I)
        idx = [i for i, name in enumerate(header) if pattern.match(name.strip())]
        if len(idx) != 1:
            return None
        found.append(idx[0])
    return found


MAX_PERIOD_US = 2**32 - 1  # the capture's sample_period_us is a u32


def _period_us(rate_hz: float, what: str) -> int:
    """The sample period in whole microseconds of rate_hz, which must give one of 1 us to MAX_PERIOD_US."""
    if not math.isfinite(rate_hz) or rate_hz <= 0:
        raise UsageError(f"{what} {rate_hz:g} Hz is not a sample rate (a number above 0)")
    period = round(1e6 / rate_hz)
    if not 1 <= period <= MAX_PERIOD_US:
        raise UsageError(f"{what} {rate_hz:g} Hz gives a period of {1e6 / rate_hz:g} us; captures hold 1 us to 71 min")
    return period


def uniform_period_us(
    t_s: npt.NDArray[np.float64], rate_hz: float | None, what: str = "time column"
) -> tuple[int, str]:
    """The sample period (us) of rows taken as uniformly spaced: at rate_hz if given, else at N/duration of
    their times t_s (s); and how, in words."""
    if rate_hz is not None:
        return _period_us(rate_hz, "--rate"), f"uniform at the given {rate_hz:g} Hz"
    if t_s.size < 2 or not np.all(np.isfinite(t_s)) or t_s[-1] <= t_s[0]:
        raise UsageError(f"cannot infer the sample rate from the {what}; give --rate HZ")
    rate = (t_s.size - 1) / (t_s[-1] - t_s[0])
    return _period_us(rate, f"the {what}' rate" if what.endswith("s") else f"the {what}'s rate"), (
        f"uniform at N/duration of the {what} = {rate:.4f} Hz (each row's own time is kept as its "
        "log_time but not used as device time: host receive times arrive in bursts)"
    )


def _as_counts(values: npt.NDArray[np.float64], what: str, offset: int) -> IntArray:
    if not np.all(np.isfinite(values)):
        raise UsageError(f"{what}: the source has missing or non-numeric values")
    rounded = np.rint(values)
    if np.max(np.abs(values - rounded)) > 1e-6:
        raise UsageError(f"{what}: the values are not integer counts; hilstation keeps raw counts (scale them back)")
    counts = rounded.astype(np.int64) - offset
    if counts.min() < -32768 or counts.max() > 32767:
        raise UsageError(f"{what}: counts outside the 16-bit range (an offset such as --preset xsens-imutk needed?)")
    return counts


@dataclass(frozen=True)
class ColumnMap:
    """Which CSV columns hold what, and the factor turning each column's values into counts."""

    gyro: tuple[str, str, str] | None = None
    accel: tuple[str, str, str] | None = None
    temp: str | None = None
    time: str | None = None
    counts_per_unit: dict[str, float] = field(default_factory=dict)  # column -> counts per unit of the column


def _column(header: list[str], name: str, path: Path) -> int:
    stripped = [h.strip() for h in header]
    if name not in stripped:
        raise UsageError(f"{path}: no column {name!r}; the header is {header}")
    return stripped.index(name)


def read_csv(
    path: Path, preset: Preset, *, rate_hz: float | None = None, columns: ColumnMap | None = None
) -> ImportedData:
    """A CSV with named columns: gyro_{x,y,z}..., acc[el]_{x,y,z}..., optional temp..., optional t...

    `columns` names them explicitly and gives a factor per column for values that are not counts (e.g.
    a gyro column in deg/s with --scale gx=131 becomes MPU-6050 counts).
    """
    columns = columns or ColumnMap()
    header, body = _csv_rows(path)
    cols = _csv_columns(header, columns, path)
    try:
        data = np.array([[float(x) for x in row] for row in body], dtype=np.float64)
    except ValueError as exc:
        raise UsageError(f"{path}: a row is not numeric ({exc})") from exc
    for name, factor in columns.counts_per_unit.items():
        data[:, _column(header, name, path)] *= factor
    times = data[:, cols.time] if cols.time is not None else None
    period_us, timing = uniform_period_us(times if times is not None else np.zeros(0), rate_hz)
    if preset.gyro_lsb_per_dps is None or preset.accel_lsb_per_g is None:
        raise UsageError(
            f"preset {preset.name} has no scales for CSV input: give --gyro-lsb-per-dps and --accel-lsb-per-g"
        )
    names = [header[i] for i in (*cols.gyro, *cols.accel)]
    return ImportedData(
        gyro_raw_lsb=_as_counts(data[:, cols.gyro], "gyro", preset.count_offset),
        accel_raw_lsb=_as_counts(data[:, cols.accel], "accelerometer", preset.count_offset),
        temp_raw_lsb=_as_counts(data[:, cols.temp], "temperature", 0) if cols.temp is not None else None,
        sample_period_us=period_us,
        gyro_lsb_per_dps=preset.gyro_lsb_per_dps,
        accel_lsb_per_g=preset.accel_lsb_per_g,
        temp_lsb_per_degc=preset.temp_lsb_per_degc,
        temp_offset_degc=preset.temp_offset_degc,
        source_time_ns=_time_ns(times) if times is not None else None,
        source={
            "format": "csv",
            "header": [h.strip() for h in header],
            "files": [{"path": str(path), "sha256": _sha256(path), "rows": int(data.shape[0])}],
            "preset": preset.name,
            "preset_description": preset.description,
            "columns": {
                "gyro": names[:3],
                "accel": names[3:],
                "temp": header[cols.temp] if cols.temp is not None else None,
                "time": header[cols.time] if cols.time is not None else None,
            },
            "timing": timing,
            "counts_per_unit": dict(columns.counts_per_unit),
        },
    )


def _csv_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    """The header and the data rows (blank lines dropped) of a CSV, each row as wide as the header."""
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror}") from exc
    except (UnicodeDecodeError, csv.Error) as exc:
        raise UsageError(f"{path} is not a text CSV file ({exc})") from exc
    header = rows[0] if rows else []
    body = [row for row in rows[1:] if row]  # blank lines are not rows
    if len(body) < 2:
        raise UsageError(f"{path} has {len(body)} data rows; a capture needs at least 2")
    for line, row in enumerate(rows[1:], start=2):
        if row and len(row) != len(header):
            raise UsageError(f"{path}: line {line} has {len(row)} columns, the header {len(header)}")
    return header, body


@dataclass(frozen=True)
class _CsvColumns:
    """Indices into a CSV's header: the gyro's x, y, z, the accelerometer's, the temperature and the time
    (None: the file has none)."""

    gyro: list[int]
    accel: list[int]
    temp: int | None
    time: int | None


def _csv_columns(header: list[str], columns: ColumnMap, path: Path) -> _CsvColumns:
    """The columns named by `columns`, else found by their names in the header."""
    gyro_cols = [_column(header, c, path) for c in columns.gyro] if columns.gyro else _find_columns(header, r"gyro?")
    accel_cols = (
        [_column(header, c, path) for c in columns.accel]
        if columns.accel
        else _find_columns(header, r"acc(el(erometer)?)?")
    )
    if gyro_cols is None or accel_cols is None:
        raise UsageError(
            f"{path}: need columns gyro_x/y/z and acc_x/y/z (or accel_...; or name them with --map); "
            f"the header is {header}"
        )
    temp_cols = (
        [_column(header, columns.temp, path)]
        if columns.temp
        else [i for i, n in enumerate(header) if n.strip().lower().startswith("temp")]
    )
    time_cols = (
        [_column(header, columns.time, path)]
        if columns.time
        else [i for i, n in enumerate(header) if re.match(r"^(t|time)(_|$)", n.strip(), re.I)]
    )
    return _CsvColumns(gyro_cols, accel_cols, temp_cols[0] if temp_cols else None, time_cols[0] if time_cols else None)


def _read_txyz(path: Path) -> npt.NDArray[np.float64]:
    try:
        data = np.loadtxt(path, dtype=np.float64, ndmin=2)
    except OSError as exc:
        raise UsageError(f"cannot read {path}: {exc.strerror or exc}") from exc
    except ValueError as exc:
        raise UsageError(f"{path} is not whitespace-separated numbers ({exc})") from exc
    if data.shape[1] != 4:
        raise UsageError(f"{path}: expected 4 columns (t x y z), found {data.shape[1]}")
    return data


def read_imutk_pair(
    accel_path: Path, gyro_path: Path, preset: Preset, *, rate_hz: float | None = None, static_s: float = 50.0
) -> ImportedData:
    """IMU-TK style `t x y z` files, one for the accelerometer and one for the gyro, same timestamps."""
    acc, gyr = _read_txyz(accel_path), _read_txyz(gyro_path)
    if acc.shape != gyr.shape or not np.allclose(acc[:, 0], gyr[:, 0]):
        raise UsageError(f"{accel_path} and {gyro_path} do not have the same timestamps")
    period_us, timing = uniform_period_us(acc[:, 0], rate_hz)
    accel = _as_counts(acc[:, 1:], "accelerometer", preset.count_offset)
    gyro = _as_counts(gyr[:, 1:], "gyro", preset.count_offset)
    accel_scale = preset.accel_lsb_per_g
    scale_note = "from the preset"
    if accel_scale is None:
        n_static = max(10, int(static_s * 1e6 / period_us))
        static = accel[:n_static]
        # the counts summed exactly and the norm taken by math.hypot: the same last bit with every numpy (its
        # float mean and BLAS norm moved it between numpy 2.3 and 2.4, and with it the imported file's bytes)
        sums = static.astype(np.int64).sum(axis=0)
        accel_scale = math.hypot(*(int(total) / static.shape[0] for total in sums))
        scale_note = f"|mean| of the first {static_s:g} s (static, |a| = 1 g): nominal only, to be calibrated"
    return ImportedData(
        gyro_raw_lsb=gyro,
        accel_raw_lsb=accel,
        temp_raw_lsb=None,
        sample_period_us=period_us,
        gyro_lsb_per_dps=preset.gyro_lsb_per_dps or 1.0,
        accel_lsb_per_g=accel_scale,
        source_time_ns=_time_ns(acc[:, 0]),
        source={
            "format": "imu-tk t x y z pair",
            "files": [
                {"path": str(p), "sha256": _sha256(p), "rows": int(acc.shape[0]), "sensor": s}
                for p, s in ((accel_path, "accel"), (gyro_path, "gyro"))
            ],
            "preset": preset.name,
            "preset_description": preset.description,
            "count_offset": preset.count_offset,
            "accel_scale": scale_note,
            "gyro_scale_known": preset.gyro_lsb_per_dps is not None,
            "timing": timing,
        },
    )
