"""The report's figures, rendered into a folder (PNG and SVG of each) from what bench.report gathered."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hilstation.bench.report import ReportData
from hilstation.plots import paper
from hilstation.plots.allan import ACCEL_READOUT, GYRO_READOUT, AllanAxis, allan_figure, axis_from_fit, axis_from_record
from hilstation.plots.calibration import ALLAN_NOTE
from hilstation.plots.response import response_png


@dataclass(frozen=True)
class Figure:
    title: str
    png: Path
    svg: Path


def _allan_axes(data: ReportData, sensor: str) -> list[AllanAxis]:
    if data.run is not None and data.run.stationary is not None:
        st = data.run.stationary
        stats = st.gyro if sensor == "gyro" else st.accel
        return [axis_from_fit(s.axis, s.curve, s.fit) for s in stats]
    section = data.record.get("stationary", {}).get(sensor, {})
    # the shortest tau of a stored curve is one sample period
    return [
        axis_from_record(axis, section[axis], float(section[axis]["allan"]["tau_s"][0]))
        for axis in "xyz"
        if "allan" in section.get(axis, {})
    ]


def render(data: ReportData, folder: Path) -> list[Figure]:
    """Every figure the data allows, into folder; in the page's order."""
    out: list[Figure] = []

    def add(title: str, paths: list[Path]) -> None:
        out.append(Figure(title, paths[0], paths[1]))

    for sensor, unit, readout, name in (
        ("gyro", "deg/s", GYRO_READOUT, "gyro"),
        ("accel", "g", ACCEL_READOUT, "accelerometer"),
    ):
        axes = _allan_axes(data, sensor)
        if axes:
            title = f"{name} Allan deviation: {ALLAN_NOTE}"
            add(f"{name} Allan deviation", allan_figure(folder / f"allan-{sensor}.png", title, unit, axes, readout))
    run = data.run
    if run is not None and run.stationary is not None and data.chain is not None:
        st, inputs, chain = run.stationary, run.inputs, data.chain
        gyro_counts = st.used_samples(inputs.gyro_counts.astype("float64"))
        accel_counts = st.used_samples(inputs.accel_counts.astype("float64"))
        rate = gyro_counts / inputs.gyro_lsb_per_dps
        add("figure 4: the stationary angular velocity", paper.rate_figure(folder / "fig4-rate.png", rate, inputs.ts_s))
        add(
            "figure 5: drift of the integrated angle",
            paper.drift_figure(folder / "fig5-drift.png", rate, inputs.ts_s, st),
        )
        add(
            "figure 6: accelerometer angle and the filter chain's output",
            paper.angle_figure(folder / "fig6-angles.png", gyro_counts, accel_counts, chain, data.chain_label),
        )
    responses = {r.label.split()[0]: r for r in data.responses}
    if "paper" in responses and "winner" in responses:
        p, w = responses["paper"], responses["winner"]
        path = folder / "tune-response.png"
        response_png(path, p.response, w.response, paper_label=p.label, winner_label=w.label)
        add("the tuned chain's frequency response", [path, path.with_suffix(".svg")])
    return out
