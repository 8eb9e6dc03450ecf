"""The calibration figures from a stationary run: the Allan deviation of each sensor (plots/allan.py), the
paper's figures 4, 5 and 6 (plots/paper.py). Each as PNG and SVG."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from hilstation.calib.calibrate import Stationary
from hilstation.filters import FilterParams
from hilstation.plots import paper
from hilstation.plots.allan import ACCEL_READOUT, GYRO_READOUT, allan_figure, axis_from_fit

ALLAN_NOTE = "95% intervals (dotted), fitted model (dashed), asymptotes through the read-off points (dash-dot)"


def allan_figures(folder: Path, st: Stationary) -> list[Path]:
    """allan-gyro (deg/s) and allan-accel (g), PNG and SVG; returns the paths."""
    return [
        *allan_figure(
            folder / "allan-gyro.png",
            f"gyro Allan deviation: {ALLAN_NOTE}",
            "deg/s",
            [axis_from_fit(g.axis, g.curve, g.fit) for g in st.gyro],
            GYRO_READOUT,
        ),
        *allan_figure(
            folder / "allan-accel.png",
            f"accelerometer Allan deviation: {ALLAN_NOTE}",
            "g",
            [axis_from_fit(a.axis, a.curve, a.fit) for a in st.accel],
            ACCEL_READOUT,
        ),
    ]


def calibration_figures(  # noqa: PLR0917 (the run's arrays and the chain it is drawn with)
    folder: Path,
    st: Stationary,
    gyro_raw_lsb: npt.NDArray[np.integer],
    accel_raw_lsb: npt.NDArray[np.integer],
    params: FilterParams,
    params_label: str,
) -> list[Path]:
    """Every figure of a stationary run into folder: Allan deviations, the paper's figures 4 (rate), 5 (drift)
    and 6 (accelerometer angle against the complementary filter with params). Counts of the whole record, (N, 3);
    the figures use the still stretches `st` used. Returns the paths (PNG and SVG of each)."""
    gyro = st.used_samples(np.asarray(gyro_raw_lsb, dtype=np.float64))
    accel = st.used_samples(np.asarray(accel_raw_lsb, dtype=np.float64))
    return [
        *allan_figures(folder, st),
        *paper.rate_figure(folder / "fig4-rate.png", gyro / params.gyro_lsb_per_dps, params.ts_s),
        *paper.drift_figure(folder / "fig5-drift.png", gyro / params.gyro_lsb_per_dps, params.ts_s, st),
        *paper.angle_figure(folder / "fig6-angles.png", gyro, accel, params, params_label),
    ]
