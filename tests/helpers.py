"""Helpers only the tests use, over the package's own state and formats (the package does not keep them)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hilstation.filters.params import ThermalParams
from hilstation.sim import plugged
from hilstation.sim.feed import RECORD
from hilstation.tune.fusion import Fusion
from hilstation.tune.search import BResult, Variants, evaluate

# a thermal compensation of the itg3200-adxl345 board's size: cubic gyro curves and quadratic accelerometer ones
# about 25 degC, calibrated over 5 .. 45 degC
EXAMPLE_THERMAL = ThermalParams(
    enable=True,
    t_ref_c=25.0,
    t_min_c=5.0,
    t_max_c=45.0,
    gyro_c=((0.03, -0.02, 0.045), (-4e-4, 2.5e-4, 6e-4), (1.2e-5, -8e-6, -2e-5)),
    accel_c=((8e-4, -8e-4, 4.5e-3), (1e-5, 2e-5, -4e-5), (0.0, 0.0, 0.0)),
)


def unplug_all() -> None:
    """Forget every simulated board plugged into this process (their flash files stay): the next sim:// URL of
    a name reaches a new board."""
    with plugged._lock:
        plugged._boards.clear()


def decode_records(data: bytes) -> npt.NDArray[np.void]:
    """The records of a firmware host build's sensor file (sim/feed.py) as a structured array: fields gyro
    (N, 3), accel (N, 3), temp (N,)."""
    return np.frombuffer(data, dtype=RECORD)


def evaluate_b(variants: Variants, b: float) -> BResult:
    """Every pair of variants at one b of the complementary filter (fusion 0)."""
    return evaluate(variants, [Fusion(b)])[0]
