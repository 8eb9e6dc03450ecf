"""The report as one self-contained HTML page: inline style, the figures as embedded PNG (the SVG files are
kept beside it on request), every table with its units. Sections, in order: device, capture, figures,
calibration (gyro, accelerometer, Allan terms, temperature, multi-position), the thermal calibration (when the
record has one, with its figures), tuning, parameters, push history, notes. Every value comes from the record,
the capture's summary or the push log; nothing is computed here."""

from __future__ import annotations

import base64
import contextlib
import html
import math
import re
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import PurePath
from typing import Any

from hilstation import __version__
from hilstation.bench.report import ReportData
from hilstation.calib.record_model import CalibrationRecord
from hilstation.calib.record_sections import (
    AccelFigures,
    GyroFigures,
    MultiPositionSection,
    RunSource,
    StationarySection,
    TemperatureFigures,
    TermFigures,
)
from hilstation.calib.record_thermal import ThermalAxisFigures, ThermalSection, ThermalSensorFigures
from hilstation.calib.record_tuning import TunedChain
from hilstation.plots.render import Figure
from hilstation.protocol import PARAMS_BY_NAME
from hilstation.protocol.messages import SensorPart
from hilstation.protocol.paramspec import format_bits
from hilstation.report.text import MISSING, number, param_unit, param_value, plain

SECTIONS = ("device", "capture", "figures", "calibration", "tuning", "parameters", "pushes", "notes")
THERMAL = "thermal"  # the section a record with a thermal calibration adds, after "calibration"


def sections(record: CalibrationRecord) -> tuple[str, ...]:
    """The page's section ids in order: SECTIONS, with THERMAL after the calibration when the record has one."""
    if record.thermal is None:
        return SECTIONS
    at = SECTIONS.index("calibration") + 1
    return (*SECTIONS[:at], THERMAL, *SECTIONS[at:])


_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; padding: 0 1em; color: #111; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 0.92em; max-width: 100%; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
td { overflow-wrap: break-word; } td.long, p, li, figcaption, h1 { overflow-wrap: anywhere; }
th { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0 2em; } figure img { width: 100%; height: auto; box-sizing: border-box; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; } .note { color: #8a4b00; } .nw { white-space: nowrap; }
"""


class Html(str):
    """Text the page made itself, already HTML (it may hold entities and tags): a cell not escaped."""


class Num(Html):
    """A number the page formatted itself (HTML): a cell right-aligned as the numbers are."""


class Long(str):
    """A cell of text that may hold a long unbroken token (a path, a port URL, a failure message naming
    one): it may break anywhere, so that it never widens its table past the page. Other cells break
    between words only, so that a short column keeps its words whole."""


def _long(value: Any) -> Long:
    return Long(plain(value))


def _e(value: object) -> str:
    return html.escape(plain(value), quote=True)


def _table(headers: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    """An HTML table; numbers right-aligned. Headers are the page's own (they may hold entities); a cell is
    escaped unless it is Html, and printed as text.plain prints it (no repr)."""
    head = "".join(f"<th>{h}</th>" for h in headers)
    body = []
    for row in rows:
        cells = []
        for cell in row:
            if isinstance(cell, Num):
                cells.append(f'<td class="num">{cell}</td>')
            elif isinstance(cell, Html):
                cells.append(f"<td>{cell}</td>")
            elif isinstance(cell, Long):
                cells.append(f'<td class="long">{_e(cell)}</td>')
            elif isinstance(cell, (int, float)) and not isinstance(cell, bool):
                cells.append(f'<td class="num">{_e(cell)}</td>')
            else:
                cells.append(f"<td>{_e(cell)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _section(name: str, title: str, body: str) -> str:
    return f'<section id="{name}"><h2>{_e(title)}</h2>\n{body}\n</section>'


def _pairs(items: Iterable[tuple[str, Any]]) -> str:
    return _table(("", "value"), [(k, v) for k, v in items])


def _params_table(values: Mapping[str, Any]) -> str:
    """Parameter name, value as the board holds it (its schema type), unit; in the schema's order."""
    order = {name: i for i, name in enumerate(PARAMS_BY_NAME)}
    names = sorted(values, key=lambda n: (order.get(n, len(order)), n))
    return _table(
        ("parameter", "value", "unit"), [(n, Html(_e(param_value(n, values[n]))), param_unit(n)) for n in names]
    )


def _version(d: Mapping[str, Any], *keys: str) -> str:
    parts = [d.get(k) for k in keys]
    return MISSING if any(p is None for p in parts) else ".".join(plain(p) for p in parts)


def _scale(value: Any) -> str:
    return plain(value, spec=".6g")


def _device(data: ReportData) -> str:
    r = data.record
    rows: list[tuple[str, Any]] = [("board", r.board), ("device uid", r.device_uid)]
    if data.capture is not None:
        d = data.capture["device"]
        rows += [
            ("firmware", _version(d, "fw_major", "fw_minor", "fw_patch")),
            ("protocol", _version(d, "proto_major", "proto_minor")),
            ("gyro", f"{_part(d.get('gyro_part'))}, {_scale(d.get('gyro_lsb_per_dps'))} LSB/(deg/s)"),
            ("accelerometer", f"{_part(d.get('accel_part'))}, {_scale(d.get('accel_lsb_per_g'))} LSB/g"),
        ]
    schema = r.parameter_schema_hash
    rows += [
        ("record", _long(data.record_path)),
        ("record updated (UTC)", r.updated_utc),
        ("parameter schema", None if schema is None else f"0x{schema:08X}"),
    ]
    return _pairs(rows)


def _part(code: object) -> str:
    try:
        return SensorPart(int(code)).name  # type: ignore[call-overload]
    except (TypeError, ValueError):
        return f"part {plain(code)}"


_SOURCE_LABELS = (
    ("capture", "capture"),
    ("board", "board"),
    ("device_uid", "device uid"),
    ("samples", "samples"),
    ("lost_samples", "lost samples"),
    ("truncated", "truncated"),
)


def _source(src: RunSource) -> str:
    """Where a section of the record came from (calibrate's meta), each field named in words."""
    given = src.to_json()
    rows: list[tuple[str, Any]] = [
        (label, plain(given[key], missing="no") if key == "truncated" else given[key])
        for key, label in _SOURCE_LABELS
        if key in given
    ]
    rows = [(k, _long(v) if k == "capture" else v) for k, v in rows]
    rows += [(k, _long(v)) for k, v in sorted(src.extra.items())]
    return _pairs(rows)


def _capture(data: ReportData) -> str:
    info = data.capture
    if info is None:
        text = "<p>No capture given.</p>"
        r = data.record
        for section, what in ((r.stationary, "stationary estimates"), (r.multi_position, "multi-position fit")):
            if section is not None and section.source is not None:
                text += f"<p>The record's {what} came from:</p>" + _source(section.source)
        return text
    cap = info.get("capture", {})
    rows: list[tuple[str, Any]] = [
        ("file", _long(info["file"])),
        ("label", cap.get("label", "")),
        ("started (UTC)", cap.get("started_utc")),
        ("port", _long(cap.get("port"))),
        ("samples", info["samples"]),
        ("rate (Hz)", Html(_e(plain(float(info["rate_hz"]), spec=".6g")))),
        ("duration of device time (s)", Html(number(float(info["duration_s"]), ".2f"))),
        ("lost samples", info["lost_samples"]),
        ("gaps (largest, samples)", f"{plain(info['gaps'])} ({plain(info['largest_gap'])})"),
        ("outages", len(info["outages"])),
        ("device restarts", info["restarts"]),
    ]
    rows += _capture_thermal(info)
    if info.get("truncated"):
        rows.append(("note", info["truncated"]))
    params = info.get("parameters", {})
    if not params:
        return _pairs(rows) + "<p>The capture holds no board parameters (an imported recording has none).</p>"
    return _pairs(rows) + "<p>The board's parameters at the start of the capture:</p>" + _params_table(params)


CAPTURE_RANGE_CHANGES = 6  # the exits from and returns to the thermal calibration's range the capture part lists


def _capture_thermal(info: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """The thermal compensation the board ran at the start (its parameters) and the samples it flagged
    THERMAL_CLIPPED (outside its calibrated range: compensated as at the nearer end), with where it left the
    range and came back (log/summary.py's thermal)."""
    rows: list[tuple[str, Any]] = []
    params = info.get("parameters") or {}
    if "thermal_enable" in params:
        if params["thermal_enable"]:
            ref, lo, hi = (
                _e(param_value(f"thermal_{k}_c", params.get(f"thermal_{k}_c"))) for k in ("t_ref", "t_min", "t_max")
            )
            text = f"on, about {ref} degC, calibrated over {lo} to {hi} degC"
        else:
            text = "off (thermal_enable 0)"
        rows.append(("thermal compensation at the start", Html(text)))
    thermal = info.get("thermal") or {}
    out = thermal.get("out_of_cal_samples") if isinstance(thermal, Mapping) else None
    if isinstance(out, int) and not isinstance(out, bool) and out > 0:
        changes = thermal.get("range_changes") or []
        lines = [
            f"<strong>{_e(out)} samples</strong> flagged THERMAL_CLIPPED: the die temperature was outside the "
            "board's thermal calibration, and they were compensated as at the nearer end of its range"
        ]
        for change in changes[:CAPTURE_RANGE_CHANGES] if isinstance(changes, list) else []:
            c = change if isinstance(change, Mapping) else {}
            where = "left the calibrated range" if c.get("outside") else "came back into the calibrated range"
            temp = c.get("temp_c")
            at = number(temp, ".2f") if isinstance(temp, float | int) and not isinstance(temp, bool) else plain(temp)
            lines.append(_nowrap(f"sample {_e(c.get('sample_seq'))}: {where} at {_e(at)} degC"))
        if isinstance(changes, list) and len(changes) > CAPTURE_RANGE_CHANGES:
            lines.append(f"and {len(changes) - CAPTURE_RANGE_CHANGES} more exits and returns (hilstation info --json)")
        rows.append(("outside the thermal calibration", Html("<br>".join(lines))))
    return rows


def _figure(f: Figure) -> str:
    b64 = base64.b64encode(f.png.read_bytes()).decode("ascii")
    return (
        f'<figure id="fig-{_e(f.png.stem)}"><img alt="{_e(f.title)}" src="data:image/png;base64,{b64}">'
        f"<figcaption>{_e(f.title)} ({_e(f.png.name)}, {_e(f.svg.name)})</figcaption></figure>"
    )


def _figures(figures: Sequence[Figure], thermal: Sequence[Figure] = ()) -> str:
    later = '<p>The thermal calibration\'s figures are in <a href="#thermal">its section</a>.</p>' if thermal else ""
    if not figures:
        return "<p>No figures: neither the capture nor the record holds a stationary run.</p>" + later
    return "\n".join(_figure(f) for f in figures) + later


def _ci(term: TermFigures | None, factor: float) -> str:
    """A term's value and its 95% interval, in the table's unit (factor from the record's)."""
    if term is None or term.value is None:
        return "not reached"
    value = term.value * factor
    ci = term.ci95
    if ci:
        return f"{number(value, '.4g')} ({number(ci[0] * factor, '.4g')} to {number(ci[1] * factor, '.4g')})"
    return number(value, ".4g")


def _pm(values: Sequence[float | None] | None, errors: Sequence[float | None] | None, i: int, unit: str = "") -> Html:
    """values[i] +- errors[i] (5 decimals), or "not determined" where the record holds none."""
    v, e = _at(values, i), _at(errors, i)
    if v is None or e is None:
        return Html("not determined")
    return Html(f"{v:+.5f} &#177; {e:.5f}{unit}")


def _at(values: Sequence[float | None] | None, i: int) -> float | None:
    return None if values is None or i >= len(values) else values[i]


def _temperature(temp: TemperatureFigures) -> str:
    rows: list[tuple[str, Any]] = []
    if temp.range_degc is not None:
        lo, hi = temp.range_degc
        rows.append(("range degC", f"{plain(lo, spec='.2f')} to {plain(hi, spec='.2f')}"))
    slope, ci = temp.slope_dps_per_degc, temp.slope_ci95_dps_per_degc
    if slope is not None:
        for i, axis in enumerate("xyz"):
            value = f"{_e(plain(_at(slope, i), spec='+.3g'))} &#177; {_e(plain(_at(ci, i), spec='.2g'))}"
            rows.append((f"gyro {axis} bias slope deg/s/degC (95%)", Html(value)))
    if temp.note:
        rows.append(("note", temp.note))
    return "<h3>Temperature</h3>" + _pairs(rows)


_NO_GYRO = GyroFigures(*(None,) * 12)
_NO_ACCEL = AccelFigures(None, None)


def _gyro_table(st: StationarySection) -> str:
    rows: list[tuple[Any, ...]] = []
    for axis in "xyz":
        g = st.gyro.get(axis, _NO_GYRO)
        terms = g.allan_terms
        rows.append(
            (
                axis,
                _pm([g.bias_dps], [g.bias_ci95_dps], 0),
                g.bias_lsb,
                g.sigma_dps,
                g.drift_deg,
                g.drift_after_bias_deg,
                _ci(terms.get("N"), 60.0),
                _ci(terms.get("B"), 3600.0),
                _ci(terms.get("K"), 216000.0),
            )
        )
    headers: tuple[str, ...] = (
        "gyro axis", "bias deg/s (95%)", "bias LSB", "sigma deg/s", "drift raw deg", "drift after bias deg",
        "ARW deg/&#8730;h (95% interval)", "bias instability deg/h (95% interval)",
        "RRW deg/h/&#8730;h (95% interval)",
    )  # fmt: skip
    return _table(headers, rows)


def _accel_table(st: StationarySection) -> str:
    single = st.accel_single_position
    offsets = None if single is None else single.offset_g
    rows = []
    for i, axis in enumerate("xyz"):
        a = st.accel.get(axis, _NO_ACCEL)
        offset = _at(offsets, i)
        rows.append(
            (
                axis,
                a.sigma_g,
                _ci(a.allan_terms.get("N"), 9.80665 * 60.0),
                _ci(a.allan_terms.get("B"), 1000.0),
                "not determined" if offset is None else offset,
            )
        )
    headers = (
        "accel axis",
        "sigma g",
        "VRW m/s/&#8730;h (95% interval)",
        "bias instability mg (95% interval)",
        "single-position offset g",
    )
    return _table(headers, rows)


def _terms_table(st: StationarySection) -> str:
    rows = []
    for sensor, axes in (("gyro", st.gyro), ("accel", st.accel)):
        for axis in "xyz":
            figures: GyroFigures | AccelFigures | None = axes.get(axis)
            for name, t in ({} if figures is None else figures.allan_terms).items():
                ci, span = t.ci95, t.tau_range_s
                rows.append((
                    f"{sensor} {axis}", name, "not reached" if t.value is None else t.value, t.unit or "",
                    "" if not ci else f"{number(ci[0], '.4g')} to {number(ci[1], '.4g')}",
                    "" if not span else f"{number(span[0], '.3g')} to {number(span[1], '.3g')}",
                    plain(t.note, missing=""),
                ))  # fmt: skip
    return _table(("axis", "term", "value", "unit", "95% interval", "dominates tau (s)", "note"), rows)


def _stationary(st: StationarySection) -> list[str]:
    single = st.accel_single_position
    note, up = ("", None) if single is None else (single.note or "", single.up)
    parts = [
        f"<p>Still stretches used: {number(st.duration_s or 0.0, '.1f')} s.</p>",
        _gyro_table(st),
        _accel_table(st),
        "<p>Pitch and roll from the accelerometer alone: sigma "
        f"{_e(plain(st.accel_pitch_sigma_deg, spec='.4f'))} / "
        f"{_e(plain(st.accel_roll_sigma_deg, spec='.4f'))} deg. Offsets {_e(note)} (up: {_e(up)}).</p>",
        "<h3>Allan terms</h3>",
        _terms_table(st),
    ]
    if st.temperature is not None:
        parts.append(_temperature(st.temperature))
    return parts


def _multi_position(mp: MultiPositionSection) -> list[str]:
    """The multi-position fit: offsets, scale errors and misalignment with their standard errors, the poses and
    residuals, what the poses could not determine."""
    rows = [
        (
            axis,
            _pm(mp.offset_g, mp.offset_se_g, i),
            _pm(mp.scale_error, mp.scale_se, i),
            _pm(mp.misalignment_deg, mp.misalignment_se_deg, i),
        )
        for i, axis in enumerate("xyz")
    ]
    condition = mp.condition
    parts = [
        "<h3>Multi-position accelerometer fit (&#177; one standard error)</h3>",
        _table(("axis", "offset g", "scale error", "misalignment deg"), rows),
        f"<p>{_e(mp.poses)} poses; residual |a| &#8722; 1 g: rms {_e(plain(mp.residual_rms_mg, spec='.3f'))} mg, "
        f"largest {_e(plain(mp.residual_max_mg, spec='.3f'))} mg (before the fit: rms "
        f"{_e(plain(mp.residual_before_rms_mg, spec='.3f'))} mg); condition number of the fit "
        f"{_e('infinite (poorly posed)' if condition is None else plain(condition, spec='.3g'))}.</p>",
    ]
    if mp.notes:
        parts.append("<ul>" + "".join(f'<li class="note">{_e(n)}</li>' for n in mp.notes) + "</ul>")
    return parts


def measured(value: float, half: float) -> str:
    """value +- half (its 95% half-width) as a metrologist writes it: the half-width to 2 significant digits and
    the value to the same decimal place ("-2.603 +- 0.011", "+0.03088 +- 0.00086"); in a shared power of ten when
    the half-width is below 0.0001 ("+2.40e-05 +- 0.25e-05"). Plain text, the +- as the sign itself."""
    if not (math.isfinite(value) and math.isfinite(half)) or half <= 0:
        return f"{number(value, '+.5g')} \u00b1 {number(half, '.2g')}"
    lead = math.floor(math.log10(half))
    if lead >= -4:
        places = max(0, 1 - lead)
        return f"{value:+.{places}f} \u00b1 {half:.{places}f}"
    power = math.floor(math.log10(max(abs(value), half)))
    places = power - lead + 1
    scale = 10.0**power
    return f"{value / scale:+.{places}f}e{power:+03d} \u00b1 {half / scale:.{places}f}e{power:+03d}"


def _value_pm(value: float, half: float) -> Num:
    """measured() as a cell: a line that breaks before the +- (the half-width kept with it)."""
    return Num(_e(measured(value, half)).replace(" \u00b1 ", " &#177;&nbsp;"))


_POWERS = ("", "&#178;", "&#179;")


def _thermal_table(name: str, sensor: ThermalSensorFigures) -> str:
    """Per axis: the order, the midline at T_ref and c1 c2 c3 with their 95% half-widths (a dash above the
    order), what the fit leaves (rms, largest, the largest as % of the raw bins' peak-to-peak), the gap."""
    unit = _e(sensor.unit)
    rows = []
    for axis, a in zip("xyz", sensor.axes, strict=True):
        coeffs = [
            _value_pm(c, h) if k < a.order else MISSING
            for k, (c, h) in enumerate(zip(a.coeffs, a.coeffs_ci95, strict=True))
        ]
        rows.append(
            (
                axis,
                a.order,
                _value_pm(a.at_ref, a.at_ref_ci95),
                *coeffs,
                Num(number(a.residual_rms, ".3g")),
                Num(number(a.residual_max, ".3g")),
                Num(_left_percent(a)),
                Num(number(a.raw_p2p, ".3g")),
                _gap(a),
            )
        )
    quantity = "bias" if sensor.unit == "deg/s" else "reading"
    headers = (
        f"{name} axis",
        "order",
        f"{quantity} at T_ref {unit} (95%)",
        *(f"c{k + 1} {unit}/degC{_POWERS[k]} (95%)" for k in range(3)),
        f"residual rms {unit}",
        f"residual max {unit}",
        "max % of raw p-p",
        f"raw p-p {unit}",
        f"gap heating &#8722; cooling {unit} (largest)",
    )
    return _table(headers, rows)


def _left_percent(a: ThermalAxisFigures) -> str:
    return number(100.0 * a.residual_max / a.raw_p2p, ".1f") if a.raw_p2p > 0 else MISSING


def _gap(a: ThermalAxisFigures) -> Html:
    if a.gap is None or a.gap_max is None:
        return Html("no overlap of 1 degC")
    return Num(f"{_e(number(a.gap, '+.3g'))} ({_e(number(a.gap_max, '.3g'))})")


def _same_f32(param: object, value: float) -> bool:
    """Whether a parameter (an f32 on the board) holds value, to float32's precision."""
    if not isinstance(param, int | float) or isinstance(param, bool):
        return False
    return abs(float(param) - value) <= 1e-6 * max(1.0, abs(value))


def _compensation(data: ReportData, th: ThermalSection) -> Html:
    """Whether the record's parameters turn the board's compensation on, and with this fit's range."""
    params = data.record.parameters
    enable = params.get("thermal_enable")
    if enable is None:
        return Html("hold no thermal_enable: a push leaves the board's own setting (off by default)")
    if not enable:
        return Html("leave the board's compensation off (thermal_enable 0)")
    ref, lo, hi = (params.get(f"thermal_{k}_c") for k in ("t_ref", "t_min", "t_max"))
    shown = ", ".join(
        f"{label} {_e(param_value(f'thermal_{k}_c', v))}"
        for label, k, v in (("T_ref", "t_ref", ref), ("t_min", "t_min", lo), ("t_max", "t_max", hi))
    )
    text = f"turn the board's compensation on (thermal_enable 1; {shown} degC): a push applies it"
    if not all(_same_f32(v, f) for v, f in ((ref, th.t_ref_degc), (lo, th.t_min_degc), (hi, th.t_max_degc))):
        text += (
            '; <span class="note">not with this fit: its T_ref and range are another run\'s (a fit that was not '
            "enough leaves the parameters as they were)</span>"
        )
    return Html(text)


def _thermal(data: ReportData, figures: Sequence[Figure]) -> str:
    """The record's thermal section: the run (range, T_ref, ramp, samples, bins), whether the parameters turn
    compensation on, each sensor's table, the notes, the figures."""
    th = data.record.thermal
    if th is None:
        return "<p>The record holds no thermal calibration.</p>"
    heating = sum(th.bins.heating)
    cooling = len(th.bins.heating) - heating
    enough = "yes" if th.enough else '<span class="note">no: the notes below say what the run lacks</span>'
    rows: list[tuple[str, Any]] = [
        (
            "range (degC)",
            Html(
                f"{number(th.t_min_degc, '.2f')} to {number(th.t_max_degc, '.2f')} "
                f"({number(th.range_degc, '.2f')} wide)"
            ),
        ),
        ("T_ref (degC)", Html(number(th.t_ref_degc, ".4g"))),
        ("fastest ramp (degC/min, 60 s lines)", Html(number(th.ramp_max_degc_per_min, ".3g"))),
        ("still samples in the bins", th.samples),
        ("bins", f"{len(th.bins.n)} ({heating} heating, {cooling} cooling)"),
        ("enough to compensate with", Html(enough)),
        ("the record's parameters", _compensation(data, th)),
    ]
    parts = [
        _pairs(rows),
        "<p>Per axis, the midline of heating and cooling: the gyro's bias (the accelerometer's reading, gravity "
        "included) at T_ref plus c1 d + c2 d&#178; + c3 d&#179;, d = T &#8722; T_ref, of the order "
        "cross-validation chose (a dash above it). The residuals are the bins' means less the midline: what the "
        "board's compensation leaves. The gap is heating less cooling over the range both cover.</p>",
        _thermal_table("gyro", th.gyro),
        _thermal_table("accel", th.accel),
    ]
    if th.notes:
        parts.append("<ul>" + "".join(f'<li class="note">{_e(n)}</li>' for n in th.notes) + "</ul>")
    parts += [_figure(f) for f in figures]
    return "\n".join(parts)


def _calibration(data: ReportData) -> str:
    st, mp = data.record.stationary, data.record.multi_position
    parts = _stationary(st) if st is not None else ["<p>The record holds no stationary calibration.</p>"]
    if mp is not None:
        parts += _multi_position(mp)
    return "\n".join(parts)


def _candidate_row(label: str, c: TunedChain) -> tuple[Any, ...]:
    windows = "/".join(plain(w) for w in c.windows)
    return (
        label,
        Html(_e(param_value("cf_b", c.cf_b))),
        windows,
        0 if c.fusion is None else c.fusion,
        Html(_e(plain(c.sigma_pitch_deg, spec=".4f"))),
        Html(_e(plain(c.sigma_roll_deg, spec=".4f"))),
        Html(_e(plain(c.tracking_deg, spec=".4f"))),
        Html("not reached" if c.settling_s is None else _e(plain(c.settling_s, spec=".3g"))),
        Html(number(1000.0 * (c.gyro_delay_s or 0.0), ".3g")),
        Html(number(1000.0 * (c.accel_delay_s or 0.0), ".3g")),
    )


def _tuning(data: ReportData) -> str:
    t = data.record.tuning
    if t is None:
        return "<p>Not tuned.</p>"
    rows = [_candidate_row(k, c) for k, c in (("paper", t.paper), ("winner", t.winner)) if c is not None]
    headers = (
        "", "b", "windows g-med/g-avg/a-med/a-avg", "fusion", "sigma pitch deg", "sigma roll deg", "tracking deg",
        "drift recovery / settling s", "gyro delay ms", "accel delay ms",
    )  # fmt: skip
    budget_text = ", ".join(f"{k} {plain(v, missing='none', spec='.4g')}" for k, v in t.budgets.items())
    return (
        f"<p>Objective: {_e(t.objective)}; {_e(t.combinations)} combinations of "
        f"{_e(t.capture)} in {number(t.seconds or 0.0, '.1f')} s. Budgets: "
        f"{_e(budget_text)}.</p>"
        + _table(headers, rows)
        + f"<p>Why: {_e(t.why or '')}</p><p>Calibration used: {_e(t.source_of_calibration)}</p>"
    )


def _parameters(data: ReportData) -> str:
    params = data.record.parameters
    if not params:
        return "<p>The record holds no parameters.</p>"
    return _params_table(params)


# the push log's fields, in the order a lab reads them: when, what came of it, whether flash holds it, what
# changed; then where from, the rollback point and the port. Fields the page does not know follow, as text.
_PUSH_FIELDS = ("utc", "outcome", "saved", "changes", "rollback", "source", "snapshot", "port")
_PUSH_HEADERS = (
    "when (UTC)",
    "outcome",
    "saved to flash",
    "changes (board before &#8594; pushed)",
    "kind",
    "pushed from",
    "rollback point",
    "port",
)


def _logged_value(change: Mapping[str, Any], key: str) -> str:
    """A change's old or new value, from its exact bits when the log holds them (older lines have none)."""
    name = str(change.get("name", "?"))
    spec = PARAMS_BY_NAME.get(name)
    bits = change.get(f"{key}_bits")
    if spec is not None and isinstance(bits, str):
        with contextlib.suppress(ValueError):
            return format_bits(spec.type, int(bits, 16))
    return param_value(name, change[key]) if key in change else MISSING


def _nowrap(text: str) -> str:
    """HTML of text kept on one line (a time, a word, one change: the column is as wide as it needs)."""
    return f'<span class="nw">{text}</span>'


def _change_text(change: Mapping[str, Any]) -> str:
    name = change.get("name", "?")
    return _nowrap(f"{_e(name)} {_e(_logged_value(change, 'old'))} &#8594; {_e(_logged_value(change, 'new'))}")


def _when(utc: Any) -> Html:
    """The log's UTC stamp (2026-01-01T00:00:00Z) as a person writes it, on one line (the header says UTC)."""
    text = plain(utc)
    if isinstance(utc, str) and re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", utc):
        text = utc[:10] + " " + utc[11:19]
    return Html(_nowrap(_e(text)))


def _changes(value: Any) -> Html:
    if not isinstance(value, list):
        return Html(_e(value))
    if not value:
        return Html("none (the board already ran these)")
    return Html("<br>".join(_change_text(c) if isinstance(c, dict) else _e(c) for c in value))


def _saved(entry: Mapping[str, Any]) -> Html:
    """Whether flash holds the push's values: HTML."""
    if "saved" not in entry:
        return Html("not logged")
    if entry["saved"] is True:
        slot, counter = entry.get("flash_slot"), entry.get("save_counter")
        where = f" (slot {plain(slot)}, save #{plain(counter)})" if slot is not None and counter is not None else ""
        return Html(_e("yes" + where))
    unsaved = entry.get("unsaved")
    if not isinstance(unsaved, list):  # a failed or stopped push: its outcome says what flash holds
        return Html("no")
    if not unsaved:
        return Html("not saved; flash already held these values")
    n = len(unsaved)
    changes = entry.get("changes")
    changed = {c.get("name") for c in changes if isinstance(c, dict)} if isinstance(changes, list) else set()
    if set(unsaved) == changed:
        return Html(f"no: flash holds other values of {'all ' if n > 1 else ''}{n} changed parameter{'s' * (n != 1)}")
    names = ", ".join(_nowrap(_e(name)) for name in unsaved)
    return Html(f"no: flash holds other values of {n} parameter{'s' * (n != 1)}: {names}")


def _push_row(entry: Mapping[str, Any], extra: Sequence[str]) -> list[Any]:
    snapshot = entry.get("snapshot")
    return [
        _when(entry.get("utc")),
        _long(entry.get("outcome")),
        _saved(entry),
        _changes(entry.get("changes", [])),
        Html(_nowrap("rollback" if entry.get("rollback") else "push")),
        _long(entry.get("source")),
        _long("none (nothing changed)" if snapshot is None else PurePath(str(snapshot)).name),
        _long(entry.get("port")),
        *(_long(entry.get(k)) for k in extra),
    ]


def _pushes(data: ReportData) -> str:
    if not data.pushes:
        return f"<p>No pushes logged ({_e(data.push_log)}).</p>"
    extra: list[str] = []
    for entry in data.pushes:
        extra += [k for k in entry if k not in _PUSH_FIELDS and k not in _PUSH_HIDDEN and k not in extra]
    headers = [*_PUSH_HEADERS, *(html.escape(k) for k in extra)]
    rows = [_push_row(entry, extra) for entry in data.pushes]
    return f"<p>From {_e(data.push_log)}; the rollback points are in the same folder.</p>" + _table(headers, rows)


_PUSH_HIDDEN = ("flash_slot", "save_counter", "unsaved")  # shown in the "saved to flash" column


def _notes(data: ReportData) -> str:
    if not data.notes:
        return "<p>Nothing to note: the page shows all there is.</p>"
    return "<ul>" + "".join(f'<li class="note">{_e(n)}</li>' for n in data.notes) + "</ul>"


def page(data: ReportData, figures: Sequence[Figure], thermal_figures: Sequence[Figure] = ()) -> str:
    """The whole page as HTML text; thermal_figures go in the thermal calibration's section."""
    board = data.record.board or "?"
    uid = data.record.device_uid or "?"
    made = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    body = [
        _section("device", "Device", _device(data)),
        _section("capture", "Capture", _capture(data)),
        _section("figures", "Figures", _figures(figures, thermal_figures)),
        _section("calibration", "Calibration", _calibration(data)),
        *(
            [_section(THERMAL, "Thermal calibration", _thermal(data, thermal_figures))]
            if data.record.thermal is not None
            else []
        ),
        _section("tuning", "Tuning", _tuning(data)),
        _section("parameters", "Parameters (the record's, as pushed)", _parameters(data)),
        _section("pushes", "Push history", _pushes(data)),
        _section("notes", "Notes", _notes(data)),
    ]
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_e(board)} {_e(uid)}: hilstation report</title><style>{_STYLE}</style></head><body>\n"
        f"<h1>{_e(board)} <small>{_e(uid)}</small></h1>\n"
        f"<p>hilstation {_e(__version__)} report, made {made}.</p>\n" + "\n".join(body) + "\n</body></html>\n"
    )
