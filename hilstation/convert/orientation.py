"""Which filter made a capture's orientation, and the stationary sigmas the record holds for it (pure).

The board's pitch and roll come from its own filter chain with the parameters in force when each sample was
made: those at the capture's start (its metadata), as long as the parameter generation stays the start's and
the board does not restart (a param_change event says only that the generation moved, and a restarted board
may have loaded other values from its flash; the capture records neither set). The orientation's covariance
is that chain's stationary sigma, which the record holds when tune evaluated the same chain (its winner, the
paper's configuration, each filter's best); any other chain's is unknown.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from hilstation.calib.record_tuning import TuningSection

F64 = npt.NDArray[np.float64]

# the parameters that make the board's pitch and roll (docs/filter-chain.md); fusion and cf_ki are absent
# from captures and records made before the bias integrator, where they were 0
WINDOWS = ("gyro_median_len", "gyro_avg_len", "accel_median_len", "accel_avg_len")
_ZERO_IF_ABSENT = {"fusion": 0, "cf_ki": 0.0}


@dataclass(frozen=True)
class Chain:
    """A filter chain's parameters as the board holds them: b and ki as float32 (a record's 0.985 is the
    board's 0.98500001), fusion, and the four window lengths in samples."""

    cf_b: float
    fusion: int
    cf_ki: float
    windows: tuple[int, int, int, int]

    @property
    def label(self) -> str:
        ki = f" ki {self.cf_ki:g}" if self.fusion else ""
        return f"b {self.cf_b:.6g}{ki} fusion {self.fusion} windows {'/'.join(map(str, self.windows))}"


@dataclass(frozen=True)
class Evaluated:
    """A chain's stationary sigmas (deg) as a record's tuning measured them, and where (e.g. tuning.paper)."""

    where: str
    sigma_roll_deg: float
    sigma_pitch_deg: float


def chain_of(values: Mapping[str, Any]) -> Chain | None:
    """The chain in parameter values by name (a capture's parameters, a record's tuning entry); None when
    one is missing or not a number."""
    try:
        get = {k: values.get(k, _ZERO_IF_ABSENT.get(k)) for k in ("cf_b", "fusion", "cf_ki", *WINDOWS)}
        b, ki = (float(np.float32(float(get[k]))) for k in ("cf_b", "cf_ki"))
        w0, w1, w2, w3 = (int(get[k]) for k in WINDOWS)
        return Chain(b, int(get["fusion"]), ki, (w0, w1, w2, w3))
    except (TypeError, ValueError):
        return None


def evaluated_chains(tuning: TuningSection | None) -> dict[Chain, Evaluated]:
    """Every chain a record's tuning measured the stationary sigmas of: its winner, the paper's
    configuration and each filter's best (the first of equal chains is kept)."""
    if tuning is None:
        return {}
    entries = [("tuning.winner", tuning.winner), ("tuning.paper", tuning.paper)]
    entries += [(f"tuning.by_fusion.{name}", entry) for name, entry in tuning.by_fusion.items()]
    out: dict[Chain, Evaluated] = {}
    for where, entry in entries:
        if entry is None or entry.sigma_roll_deg is None or entry.sigma_pitch_deg is None:
            continue
        chain = chain_of(entry.chain_values())
        roll, pitch = float(entry.sigma_roll_deg), float(entry.sigma_pitch_deg)
        if chain is not None and chain not in out and np.isfinite([roll, pitch]).all():
            out[chain] = Evaluated(where, roll, pitch)
    return out


def start_generation(parameters: Mapping[str, Any], first_sample_generation: int) -> int:
    """The parameter generation the capture's start parameters were read at (their table's), else the first
    sample's (a capture without the table)."""
    table = parameters.get("_table")
    if isinstance(table, list) and table and isinstance(table[0], Mapping):
        try:
            return int(table[0]["generation"])
        except (KeyError, TypeError, ValueError):
            pass
    return first_sample_generation


def made_by_start_chain(param_generation: npt.NDArray[np.integer], new_boot: npt.NDArray[np.bool_], start: int) -> Any:
    """(N,) bool: the samples the start's parameters made: generation `start`, in the first sample's boot."""
    boot = np.cumsum(np.asarray(new_boot, dtype=np.int64))
    first_boot = boot == (boot[0] if boot.size else 0)
    return np.asarray(first_boot & (np.asarray(param_generation) == start), dtype=np.bool_)


def attitude_sigmas(known: npt.NDArray[np.bool_], sigma: Evaluated | None) -> F64:
    """(N, 2) roll and pitch sigma (deg) of each sample's orientation: the chain's where known, NaN elsewhere."""
    out = np.full((known.size, 2), np.nan)
    if sigma is not None:
        out[known] = (sigma.sigma_roll_deg, sigma.sigma_pitch_deg)
    return out
