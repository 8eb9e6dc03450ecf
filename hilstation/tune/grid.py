"""The tuning grid: values of b, the four window lengths and the gyro-bias integrator's gain ki, checked against
the parameter schema. ki 0 is the paper's complementary filter (fusion 0); ki > 0 is fusion 1."""

from __future__ import annotations

from dataclasses import dataclass

from hilstation.errors import UsageError
from hilstation.protocol import PARAMS_BY_NAME

FIELDS = ("b", "gyro_median_len", "gyro_avg_len", "accel_median_len", "accel_avg_len", "ki")
_SCHEMA = {"b": "cf_b", "ki": "cf_ki", **{f: f for f in FIELDS[1:5]}}
_OPTIONAL = {"ki": [0.0]}  # a grid without ki searches the paper's filter only
PAPER = {"b": 0.985, "gyro_median_len": 5, "gyro_avg_len": 5, "accel_median_len": 5, "accel_avg_len": 5, "ki": 0.0}
PAPER_B = 0.985
PAPER_WINDOWS = (5, 5, 5, 5)  # gyro median, gyro average, accel median, accel average


@dataclass(frozen=True)
class Grid:
    b: tuple[float, ...]
    gyro_median_len: tuple[int, ...]
    gyro_avg_len: tuple[int, ...]
    accel_median_len: tuple[int, ...]
    accel_avg_len: tuple[int, ...]
    ki: tuple[float, ...] = (0.0,)  # 1/s^2; 0 = the paper's complementary filter

    @property
    def size(self) -> int:
        return (
            len(self.b)
            * len(self.gyro_median_len)
            * len(self.gyro_avg_len)
            * len(self.accel_median_len)
            * len(self.accel_avg_len)
            * len(self.ki)
        )


def parse_grid(data: dict[str, object], source: str) -> Grid:
    """A grid from parsed TOML; every value must be a valid parameter value and the paper's must be present.

    source names the file in error messages.
    """
    path = source
    values: dict[str, tuple[float | int, ...]] = {}
    for name in FIELDS:
        raw = data.get(name, _OPTIONAL.get(name))
        if not isinstance(raw, list) or not raw:
            raise UsageError(f"{path}: {name} must be a non-empty list")
        spec = PARAMS_BY_NAME[_SCHEMA[name]]
        for v in raw:
            if not isinstance(v, int | float) or isinstance(v, bool) or not (spec.min <= v <= spec.max):
                raise UsageError(f"{path}: {name} = {v!r} is outside [{spec.min:g}, {spec.max:g}] {spec.unit}")
            if name not in ("b", "ki") and not float(v).is_integer():
                raise UsageError(f"{path}: {name} = {v!r} is not a whole number of samples")
        values[name] = tuple(sorted({float(v) if name in ("b", "ki") else int(v) for v in raw}))
        if PAPER[name] not in values[name]:
            raise UsageError(
                f"{path}: {name} must include the paper's value {PAPER[name]} (results are compared with it)"
            )
    return Grid(**values)  # type: ignore[arg-type]
