"""Replaying the board's raw samples through the host filter chain and comparing with the board's angles.

The host joins the board's stream at an arbitrary point, so it does not know the board's filter state. Both
pre-filters have finite memory: after (median - 1) + (average - 1) samples of a contiguous stretch, the host's
pre-filtered values equal the board's exactly (integer medians and sums). The complementary filter has
infinite memory, so at that point the host takes the board's own angle as its previous output and from there
computes every further step itself: alpha(k) = b*(alpha(k-1) + omega(k)*Ts) + (1-b)*alpha_A(k). A board whose
b, windows, bias handling, scale or tilt formula differ from the host's drifts away within a few samples.

With the gyro-bias integrator (fusion 1) the board also holds a bias estimate beta it does not send. Its
value before a step follows from that step: beta(k-1) = omega(k) - ((alpha(k) - (1-b) alpha_A(k)) / b -
alpha(k-1)) / Ts, from two of the board's angles; the host takes it, steps beta as the board does, and
compares from the sample after (the float32 angles put about 6e-6 deg/s per degree of angle into it).

A stretch ends at a lost sample (a gap in sample_seq) or where the board restarted a filter (FILTER_RESET);
the next stretch warms up again.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.filters import FilterParams
from hilstation.filters.chain import FilterChain
from hilstation.filters.complementary import ComplementaryFilter
from hilstation.protocol.messages import SampleFlag

DEFAULT_TOLERANCE_DEG = 1e-3  # float32 board vs float64 host recursion: 2.7e-5 deg measured (filter vectors)


@dataclass(frozen=True, slots=True)
class BoardStream:
    """What the board sent, one row per SAMPLE (N rows)."""

    sample_seq: npt.NDArray[np.int64]  # (N,)
    sample_flags: npt.NDArray[np.int64]  # (N,)
    gyro_raw_lsb: npt.NDArray[np.int64]  # (N, 3)
    accel_raw_lsb: npt.NDArray[np.int64]  # (N, 3)
    temp_raw_lsb: npt.NDArray[np.int64]  # (N,) the die temperature's counts (the thermal compensation's input)
    pitch_deg: npt.NDArray[np.float64]  # (N,) the board's filtered angles
    roll_deg: npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class Comparison:
    samples: int
    compared: int
    stretches: int
    warmup_samples: int  # per stretch
    max_pitch_err_deg: float
    max_roll_err_deg: float
    worst_index: int  # row of the largest difference (-1 if nothing was compared)
    host_pitch_deg: npt.NDArray[np.float64]  # (N,), NaN where not compared
    host_roll_deg: npt.NDArray[np.float64]

    @property
    def max_err_deg(self) -> float:
        return max(self.max_pitch_err_deg, self.max_roll_err_deg)

    def passed(self, tolerance_deg: float) -> bool:
        return self.compared > 0 and self.max_err_deg <= tolerance_deg


def warmup(params: FilterParams) -> int:
    """Samples after which the host's pre-filters hold the same windows as the board's."""
    gyro = (params.gyro_median_len - 1) + (params.gyro_avg_len - 1)
    accel = (params.accel_median_len - 1) + (params.accel_avg_len - 1)
    return max(gyro, accel)


def stretches(seq: npt.NDArray[np.int64], flags: npt.NDArray[np.int64]) -> list[tuple[int, int]]:
    """[start, end) row ranges without a gap in sample_seq (u32, wrapping) and without a FILTER_RESET inside."""
    n = seq.shape[0]
    if n == 0:
        return []
    gap = (np.diff(seq) & 0xFFFFFFFF) != 1
    reset = (flags[1:] & int(SampleFlag.FILTER_RESET)) != 0
    cuts = np.flatnonzero(gap | reset) + 1
    bounds = [0, *cuts.tolist(), n]
    return [(a, b) for a, b in itertools.pairwise(bounds) if b > a]


def compare(stream: BoardStream, params: FilterParams) -> Comparison:
    """Host chain vs the board's pitch/roll on every sample after each stretch's warm-up (see module doc)."""
    n = stream.sample_seq.shape[0]
    host_pitch = np.full(n, np.nan)
    host_roll = np.full(n, np.nan)
    w = warmup(params)
    used = 0
    for a, b in stretches(stream.sample_seq, stream.sample_flags):
        if b - a < w + 2:
            continue
        used += 1
        out = FilterChain(params).process(stream.gyro_raw_lsb[a:b], stream.accel_raw_lsb[a:b], stream.temp_raw_lsb[a:b])
        for host, board, rate, acc in (
            (host_pitch, stream.pitch_deg, out.rate_dps[:, 1], out.accel_pitch_deg),
            (host_roll, stream.roll_deg, out.rate_dps[:, 0], out.accel_roll_deg),
        ):
            cf = ComplementaryFilter(params.b, params.ts_s, params.fusion, params.cf_ki)
            if params.fusion == 0:
                cf.start_at(float(board[a + w]))
                host[a + w + 1 : b] = cf.process(rate[w + 1 :], acc[w + 1 :])
                continue
            k = w + 1  # beta before step k from the board's angles at k - 1 and k
            cf.start_at(float(board[a + k]), _bias_after(cf, board[a + k - 1], board[a + k], rate[k], acc[k]))
            host[a + k + 1 : b] = cf.process(rate[k + 1 :], acc[k + 1 :])
    pitch_err = np.abs(host_pitch - stream.pitch_deg)
    roll_err = np.abs(host_roll - stream.roll_deg)
    compared = int(np.count_nonzero(~np.isnan(host_pitch)))
    if compared == 0:
        return Comparison(n, 0, used, w, float("nan"), float("nan"), -1, host_pitch, host_roll)
    worst = np.fmax(pitch_err, roll_err)
    return Comparison(
        n,
        compared,
        used,
        w,
        float(np.nanmax(pitch_err)),
        float(np.nanmax(roll_err)),
        int(np.nanargmax(worst)),
        host_pitch,
        host_roll,
    )


def _bias_after(cf: ComplementaryFilter, before: float, after: float, rate_dps: float, accel_deg: float) -> float:
    """fusion 1's beta after a step, from the angles the board gave before and after it."""
    b, ts = cf.b, cf.ts_s
    if b == 0.0:
        return 0.0  # the angle is the accelerometer's; beta never reaches it
    beta_before = float(rate_dps) - ((float(after) - (1.0 - b) * float(accel_deg)) / b - float(before)) / ts
    return beta_before + cf.ki * ts * (float(after) - float(accel_deg))
