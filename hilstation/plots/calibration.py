"""The calibration figures from a stationary run: the Allan deviation of each sensor (plots/allan.py), the
paper's figures 4, 5 and 6 (plots/paper.py). Each as PNG and SVG."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from hilstation.calib.calibrate import Stationary
from hilstation.filters import FilterParams
from hilstation.plots import paper
from hilstation.plots.allan import ACCEL_READOUT, GYRO_READOUT, AllanAxis, allan_figure, axis_from_fit
from hilstation.plots.render import Figure

ALLAN_NOTE = "95% intervals (dotted), fitted model (dashed), asymptotes through the read-off points (dash-dot)"


def allan_figures(folder: Path, gyro: list[AllanAxis], accel: list[AllanAxis]) -> list[Figure]:
    """allan-gyro (deg/s) and allan-accel (g), PNG and SVG, of the axes given (none: no figure)."""
    out = []
    for axes, sensor, name, unit, readout in (
        (gyro, "gyro", "gyro", "deg/s", GYRO_READOUT),
        (accel, "accel", "accelerometer", "g", ACCEL_READOUT),
    ):
        if axes:
            png, svg = allan_figure(
                folder / f"allan-{sensor}.png", f"{name} Allan deviation: {ALLAN_NOTE}", unit, axes, readout
            )
            out.append(Figure(f"{name} Allan deviation", png, svg))
    return out


def calibration_figures(  # noqa: PLR0917 (the run's arrays and the chain it is drawn with)
    folder: Path,
    st: Stationary,
    gyro_raw_lsb: npt.NDArray[np.integer],
    accel_raw_lsb: npt.NDArray[np.integer],
    params: FilterParams,
    params_label: str,
    *,
    temp_degc: npt.NDArray[np.float64] | None = None,
) -> list[Figure]:
    """Every figure of a stationary run into folder: Allan deviations, the paper's figures 4 (rate), 5 (drift)
    and 6 (accelerometer angle against the complementary filter with params, thermally compensated at temp_degc
    when params turn that on). Counts of the whole record, (N, 3), its die temperature (N,) degC or None; the
    figures use the still stretches `st` used."""
    gyro = st.used_samples(np.asarray(gyro_raw_lsb, dtype=np.float64))
    accel = st.used_samples(np.asarray(accel_raw_lsb, dtype=np.float64))
    temp = None if temp_degc is None else st.used_samples(np.asarray(temp_degc, dtype=np.float64))
    rate = gyro / params.gyro_lsb_per_dps

    def fig(title: str, paths: list[Path]) -> Figure:
        return Figure(title, paths[0], paths[1])

    return [
        *allan_figures(
            folder,
            [axis_from_fit(g.axis, g.curve, g.fit) for g in st.gyro],
            [axis_from_fit(a.axis, a.curve, a.fit) for a in st.accel],
        ),
        fig(
            "figure 4: the stationary angular velocity", paper.rate_figure(folder / "fig4-rate.png", rate, params.ts_s)
        ),
        fig(
            "figure 5: drift of the integrated angle",
            paper.drift_figure(folder / "fig5-drift.png", rate, params.ts_s, st),
        ),
        fig(
            "figure 6: accelerometer angle and the filter chain's output",
            paper.angle_figure(folder / "fig6-angles.png", gyro, accel, params, params_label, temp_degc=temp),
        ),
    ]
