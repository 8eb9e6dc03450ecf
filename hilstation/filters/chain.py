"""The whole firmware filter chain, streaming, with the device's live parameters."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from hilstation.filters.complementary import ComplementaryFilter
from hilstation.filters.moving import CausalAverage, CausalMedian
from hilstation.filters.params import FilterParams
from hilstation.filters.thermal import ThermalCompensation
from hilstation.filters.tilt import accel_pitch_roll_deg

F32Array = npt.NDArray[np.float32]


@dataclass(frozen=True, slots=True)
class ChainOutput:
    """One block through the chain; every array has the block's length B (vectors: shape (B, 3))."""

    rate_dps: F32Array  # pre-filtered, scaled, bias-corrected gyro rate
    accel_g: F32Array  # pre-filtered, scaled, offset-corrected acceleration
    accel_pitch_deg: F32Array
    accel_roll_deg: F32Array
    pitch_deg: F32Array  # complementary-filtered
    roll_deg: F32Array
    thermal_clipped: npt.NDArray[np.bool_]  # (B,): compensation on, die temperature outside [t_min, t_max]


class FilterChain:
    """median -> average -> scale/bias -> (accel: pitch/roll) -> complementary filter, per axis.

    Pitch fuses gyro Y with the accelerometer pitch, roll fuses gyro X with the accelerometer roll.
    """

    def __init__(self, params: FilterParams) -> None:
        self.params = params
        self._gyro_median = CausalMedian(params.gyro_median_len)
        self._gyro_avg = CausalAverage(params.gyro_avg_len)
        self._accel_median = CausalMedian(params.accel_median_len)
        self._accel_avg = CausalAverage(params.accel_avg_len)
        self._pitch = ComplementaryFilter(params.b, params.ts_s, params.fusion, params.cf_ki)
        self._roll = ComplementaryFilter(params.b, params.ts_s, params.fusion, params.cf_ki)
        f32 = np.float32
        self._gyro_scale = f32(params.gyro_lsb_per_dps)
        self._accel_scale = f32(params.accel_lsb_per_g)
        self._bias = np.asarray(params.gyro_bias_dps, dtype=np.float32)
        self._offset = np.asarray(params.accel_offset_g, dtype=np.float32)
        self._thermal = ThermalCompensation(params)

    def retune(self, params: FilterParams) -> bool:
        """Switch to new parameters between two samples, as the firmware does on a parameter change.

        Stages whose window length is unchanged keep their state (a new b or bias takes effect on the next
        sample without a transient); a stage whose length changed restarts. True if any stage restarted.
        """
        old = self.params
        fresh = FilterChain(params)
        restarted = False
        for name in ("gyro_median", "gyro_avg", "accel_median", "accel_avg"):
            if getattr(old, f"{name}_len") == getattr(params, f"{name}_len"):
                setattr(fresh, f"_{name}", getattr(self, f"_{name}"))
            else:
                restarted = True
        for angle in ("_pitch", "_roll"):
            fresh_filter: ComplementaryFilter = getattr(fresh, angle)
            fresh_filter.continue_from(getattr(self, angle))
        self.__dict__.update(fresh.__dict__)
        return restarted

    def reset(self) -> None:
        for stage in (self._gyro_median, self._gyro_avg, self._accel_median, self._accel_avg, self._pitch, self._roll):
            stage.reset()

    def process(
        self, gyro_raw_lsb: npt.ArrayLike, accel_raw_lsb: npt.ArrayLike, temp_raw_lsb: npt.ArrayLike | None = None
    ) -> ChainOutput:
        """gyro_raw_lsb, accel_raw_lsb: integer counts, shape (B, 3); temp_raw_lsb: the die temperature's counts,
        shape (B,), needed when the parameters turn thermal compensation on (ValueError without it)."""
        gyro_avg = self._gyro_avg.process(self._gyro_median.process(gyro_raw_lsb))
        accel_avg = self._accel_avg.process(self._accel_median.process(accel_raw_lsb))
        rate_dps = (gyro_avg / self._gyro_scale - self._bias).astype(np.float32)
        accel_g = (accel_avg / self._accel_scale - self._offset).astype(np.float32)
        clipped = self._thermal.apply(temp_raw_lsb, rate_dps, accel_g)
        acc_pitch, acc_roll = accel_pitch_roll_deg(accel_g)
        pitch = self._pitch.process(rate_dps[:, 1], acc_pitch)
        roll = self._roll.process(rate_dps[:, 0], acc_roll)
        return ChainOutput(rate_dps, accel_g, acc_pitch, acc_roll, pitch, roll, clipped)


def run_chain(
    params: FilterParams,
    gyro_raw_lsb: npt.ArrayLike,
    accel_raw_lsb: npt.ArrayLike,
    temp_raw_lsb: npt.ArrayLike | None = None,
) -> ChainOutput:
    """The chain over a whole record at once (same result as streaming it block by block)."""
    return FilterChain(params).process(gyro_raw_lsb, accel_raw_lsb, temp_raw_lsb)
