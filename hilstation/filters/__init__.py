"""The firmware's filter chain, exactly as the device runs it (pure: numpy only, no I/O).

raw counts -> causal moving median -> causal moving average -> scale, minus bias/offset
  gyro:  rate_dps                                          \
  accel: accel_g -> accelerometer pitch/roll (deg)  -> complementary filter -> pitch_deg, roll_deg

Every stage is streaming: feed blocks of any length and the output equals one pass over the whole
record. See docs/filter-chain.md for the exact arithmetic the C firmware must match.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from hilstation.filters.chain import ChainOutput, FilterChain, run_chain
    from hilstation.filters.complementary import ComplementaryFilter
    from hilstation.filters.moving import CausalAverage, CausalMedian
    from hilstation.filters.params import FilterParams
    from hilstation.filters.tilt import accel_pitch_roll_deg

# Each name is imported from its module when first asked for (PEP 562): a command that only reads or writes the
# parameters (calibrate, export) loads the parameters' module and not the chain's (nor numba, which the chain's
# recursions compile on, filters/iir.py).
_HOME = {
    "CausalAverage": "moving",
    "CausalMedian": "moving",
    "ChainOutput": "chain",
    "ComplementaryFilter": "complementary",
    "FilterChain": "chain",
    "FilterParams": "params",
    "accel_pitch_roll_deg": "tilt",
    "run_chain": "chain",
}
__all__ = [
    "CausalAverage",
    "CausalMedian",
    "ChainOutput",
    "ComplementaryFilter",
    "FilterChain",
    "FilterParams",
    "accel_pitch_roll_deg",
    "run_chain",
]


def __getattr__(name: str) -> object:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{home}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOME))
