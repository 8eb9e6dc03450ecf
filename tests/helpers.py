"""Helpers only the tests use, over the package's own state and formats (the package does not keep them)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from hilstation.sim import plugged
from hilstation.sim.feed import RECORD
from hilstation.tune.fusion import Fusion
from hilstation.tune.search import BResult, Variants, evaluate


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
