"""What a filter chain costs in time (pure): the pre-filters' delay and the fusion's settling after a step of
the accelerometer angle, in seconds."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from hilstation.tune.fusion import Fusion

F64 = npt.NDArray[np.float64]
SETTLE_BAND = 0.02  # settled: within 2 % of the step


def delay_s(median_len: int, avg_len: int, ts_s: float) -> float:
    """The delay of a median of median_len and an average of avg_len samples: (n - 1) / 2 samples each."""
    return ((median_len - 1) / 2 + (avg_len - 1) / 2) * ts_s


def settling_s(setting: Fusion | float, accel_median_len: int, accel_avg_len: int, ts_s: float) -> float:
    """Time until the output stays within 2 % after a unit step of the accelerometer angle (gyro still)."""
    fusion = setting if isinstance(setting, Fusion) else Fusion(setting)
    return float(settling_times_s(fusion, [(accel_median_len, accel_avg_len)], ts_s)[0])


def settling_times_s(setting: Fusion, accel_keys: Sequence[tuple[int, int]], ts_s: float) -> F64:
    """settling_s for every accelerometer (median, average), (A,) s, from one step response of the path.

    A unit step at sample 1 leaves a median of m one at sample 1 + m // 2 (the lower middle of the window
    turns when more than half of it is new) and an average of q then ramps it over q samples: the path's
    response is the average over q of its step response delayed by m // 2 (the path is linear)."""
    path = setting.paths(ts_s)
    longest = max(m // 2 + q for m, q in accel_keys)
    n = max(50, path.decay_samples(1e-4)) + longest + 1
    step = np.ones(n)
    step[0] = 0.0
    response = path.accel(step[None, :])[0][0]  # at rest on 0 before the step
    run = np.concatenate([np.zeros(longest + 1), np.cumsum(response)])  # run[j + longest + 1] = sum of response[:j + 1]
    at = np.arange(n) + longest + 1
    out = np.empty(len(accel_keys))
    for i, (m, q) in enumerate(accel_keys):
        d = m // 2
        y = (run[at - d] - run[at - d - q]) / q
        outside = np.flatnonzero(np.abs(1.0 - y) > SETTLE_BAND)
        out[i] = (outside[-1] + 1) * ts_s if outside.size else 0.0
    return out
