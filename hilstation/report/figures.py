"""The report's figures, rendered into a folder (PNG and SVG of each) from what bench.report gathered: the
calibration's (plots/calibration.py) when a capture was given, else the Allan deviations of the record's own
curves, and the tuned chain's frequency response; and apart, the thermal calibration's (plots/thermal.py) from
the record's thermal section."""

from __future__ import annotations

from pathlib import Path

from hilstation.bench.report import ReportData
from hilstation.plots.allan import AllanAxis, axis_from_record
from hilstation.plots.calibration import allan_figures, calibration_figures
from hilstation.plots.render import Figure
from hilstation.plots.response import response_png
from hilstation.plots.thermal import thermal_figures


def _record_axes(data: ReportData, sensor: str) -> list[AllanAxis]:
    st = data.record.stationary
    if st is None:
        return []
    axes = st.gyro if sensor == "gyro" else st.accel
    # the shortest tau of a stored curve is one sample period
    return [
        axis_from_record(axis, f.allan, f.allan_terms, f.allan.tau_s[0])
        for axis in "xyz"
        if (f := axes.get(axis)) is not None and f.allan is not None and f.allan.tau_s
    ]


def render(data: ReportData, folder: Path) -> list[Figure]:
    """Every figure the data allows, into folder; in the page's order."""
    run = data.run
    if run is not None and run.stationary is not None and data.chain is not None:
        inputs = run.inputs
        out = calibration_figures(
            folder,
            run.stationary,
            inputs.gyro_counts,
            inputs.accel_counts,
            data.chain,
            data.chain_label,
            temp_degc=inputs.temp_degc,
        )
    else:
        out = allan_figures(folder, _record_axes(data, "gyro"), _record_axes(data, "accel"))
    responses = {r.role: r for r in data.responses}
    if "paper" in responses and "winner" in responses:
        p, w = responses["paper"], responses["winner"]
        path = folder / "tune-response.png"
        response_png(path, p.response, w.response, paper_label=p.label, winner_label=w.label)
        out.append(Figure("the tuned chain's frequency response", path, path.with_suffix(".svg")))
    return out


def render_thermal(data: ReportData, folder: Path) -> list[Figure]:
    """The thermal calibration's figures (gyro, accelerometer) into folder; none when the record has no thermal
    section."""
    section = data.record.thermal
    return [] if section is None else thermal_figures(folder, section)
