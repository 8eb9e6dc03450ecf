"""The report as one self-contained HTML page: inline style, the figures as embedded PNG (the SVG files are
kept beside it on request), every table with its units. Sections, in order: device, capture, figures,
calibration (gyro, accelerometer, Allan terms, temperature, multi-position), tuning, parameters, push history,
notes. Every value comes from the record, the capture's summary or the push log; nothing is computed here."""

from __future__ import annotations

import base64
import html
import math
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from hilstation import __version__
from hilstation.bench.report import ReportData
from hilstation.plots.render import Figure
from hilstation.protocol.messages import SensorPart

SECTIONS = ("device", "capture", "figures", "calibration", "tuning", "parameters", "pushes", "notes")

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #111; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0 2em; } figure img { width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; } .note { color: #8a4b00; }
"""


def _e(value: object) -> str:
    return html.escape(str(value), quote=True)


def _num(value: Any, spec: str = ".5g") -> str:
    if value is None:
        return "not reached"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else format(value, spec)
    return _e(value)


def _table(headers: Sequence[str], rows: Iterable[Sequence[Any]], *, ours: bool = False) -> str:
    """An HTML table; numbers right-aligned. Text is escaped, unless ours: headers and cells the page made
    itself, which may hold entities (&#177;, &#8730;)."""
    esc: Callable[[object], str] = str if ours else _e
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = []
    for row in rows:
        cells = []
        for cell in row:
            if isinstance(cell, (int, float)) and not isinstance(cell, bool):
                cells.append(f'<td class="num">{_num(cell)}</td>')
            else:
                cells.append(f"<td>{'not reached' if cell is None else esc(cell)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _section(name: str, title: str, body: str) -> str:
    return f'<section id="{name}"><h2>{_e(title)}</h2>\n{body}\n</section>'


def _pairs(items: Iterable[tuple[str, Any]]) -> str:
    return _table(("", "value"), [(k, v) for k, v in items])


def _device(data: ReportData) -> str:
    r = data.record
    rows: list[tuple[str, Any]] = [("board", r.get("board", "?")), ("device uid", r.get("device_uid", "?"))]
    if data.capture is not None:
        d = data.capture["device"]
        rows += [
            ("firmware", f"{d.get('fw_major')}.{d.get('fw_minor')}.{d.get('fw_patch')}"),
            ("protocol", f"{d.get('proto_major')}.{d.get('proto_minor')}"),
            ("gyro", f"{_part(d.get('gyro_part'))}, {d.get('gyro_lsb_per_dps')} LSB/(deg/s)"),
            ("accelerometer", f"{_part(d.get('accel_part'))}, {d.get('accel_lsb_per_g')} LSB/g"),
        ]
    rows += [
        ("record", str(data.record_path)),
        ("record updated (UTC)", r.get("updated_utc", "?")),
        ("parameter schema", r.get("parameter_schema_hash", "?")),
    ]
    return _pairs(rows)


def _part(code: object) -> str:
    try:
        return SensorPart(int(code)).name  # type: ignore[call-overload]
    except (TypeError, ValueError):
        return f"part {code}"


def _capture(data: ReportData) -> str:
    info = data.capture
    if info is None:
        src = data.record.get("stationary", {}).get("source")
        text = "<p>No capture given.</p>"
        if isinstance(src, dict):
            text += "<p>The record's stationary estimates came from:</p>" + _pairs(sorted(src.items()))
        return text
    cap = info.get("capture", {})
    rows: list[tuple[str, Any]] = [
        ("file", info["file"]),
        ("label", cap.get("label", "")),
        ("started (UTC)", cap.get("started_utc", "?")),
        ("port", cap.get("port", "?")),
        ("samples", info["samples"]),
        ("rate (Hz)", round(float(info["rate_hz"]), 3)),
        ("duration of device time (s)", round(float(info["duration_s"]), 2)),
        ("lost samples", info["lost_samples"]),
        ("gaps (largest, samples)", f"{info['gaps']} ({info['largest_gap']})"),
        ("outages", len(info["outages"])),
        ("device restarts", info["restarts"]),
    ]
    if info.get("truncated"):
        rows.append(("note", info["truncated"]))
    params = info.get("parameters", {})
    return _pairs(rows) + "<p>The board's parameters at the start of the capture:</p>" + _pairs(params.items())


def _figures(figures: Sequence[Figure]) -> str:
    if not figures:
        return "<p>No figures: neither the capture nor the record holds a stationary run.</p>"
    parts = []
    for f in figures:
        b64 = base64.b64encode(f.png.read_bytes()).decode("ascii")
        parts.append(
            f'<figure id="fig-{_e(f.png.stem)}"><img alt="{_e(f.title)}" src="data:image/png;base64,{b64}">'
            f"<figcaption>{_e(f.title)} ({_e(f.png.name)}, {_e(f.svg.name)})</figcaption></figure>"
        )
    return "\n".join(parts)


def _ci(term: dict[str, Any] | None, factor: float) -> str:
    if not term or term.get("value") is None:
        return "not reached"
    value = float(term["value"]) * factor
    ci = term.get("ci95")
    if ci:
        return f"{value:.4g} [{float(ci[0]) * factor:.4g}, {float(ci[1]) * factor:.4g}]"
    return f"{value:.4g}"


def _calibration(data: ReportData) -> str:
    st = data.record.get("stationary")
    parts: list[str] = []
    if isinstance(st, dict):
        parts.append(f"<p>Still stretches used: {_num(float(st.get('duration_s', 0.0)), '.1f')} s.</p>")
        gyro = st.get("gyro", {})
        rows: list[tuple[Any, ...]] = []
        for axis in "xyz":
            g = gyro.get(axis, {})
            terms = g.get("allan_terms", {})
            rows.append(
                (
                    axis,
                    f"{g.get('bias_dps', 0.0):+.5f} &#177; {g.get('bias_ci95_dps', 0.0):.5f}",
                    g.get("bias_lsb"),
                    g.get("sigma_dps"),
                    g.get("drift_deg"),
                    g.get("drift_after_bias_deg"),
                    _ci(terms.get("N"), 60.0),
                    _ci(terms.get("B"), 3600.0),
                    _ci(terms.get("K"), 216000.0),
                )
            )
        headers: tuple[str, ...] = (
            "gyro axis", "bias deg/s (95%)", "bias LSB", "sigma deg/s", "drift raw deg", "drift after bias deg",
            "ARW deg/&#8730;h [95%]", "bias instability deg/h [95%]", "RRW deg/h/&#8730;h [95%]",
        )  # fmt: skip
        parts.append(_table(headers, rows, ours=True))
        accel = st.get("accel", {})
        single = st.get("accel_single_position", {})
        offsets = single.get("offset_g", [None, None, None])
        rows = []
        for i, axis in enumerate("xyz"):
            a = accel.get(axis, {})
            terms = a.get("allan_terms", {})
            rows.append(
                (axis, a.get("sigma_g"), _ci(terms.get("N"), 9.80665 * 60.0), _ci(terms.get("B"), 1000.0), offsets[i])
            )
        headers = (
            "accel axis",
            "sigma g",
            "VRW m/s/&#8730;h [95%]",
            "bias instability mg [95%]",
            "single-position offset g",
        )
        parts.append(_table(headers, rows, ours=True))
        parts.append(
            f"<p>Pitch and roll from the accelerometer alone: sigma {_num(st.get('accel_pitch_sigma_deg'), '.4f')} / "
            f"{_num(st.get('accel_roll_sigma_deg'), '.4f')} deg. Offsets {_e(single.get('note', ''))} "
            f"(up: {_e(single.get('up', '?'))}).</p>"
        )
        rows = []
        for sensor in ("gyro", "accel"):
            for axis in "xyz":
                for name, t in st.get(sensor, {}).get(axis, {}).get("allan_terms", {}).items():
                    ci = t.get("ci95")
                    span = t.get("tau_range_s")
                    rows.append((
                        f"{sensor} {axis}", name, t.get("value"), t.get("unit", ""),
                        "" if not ci else f"{float(ci[0]):.4g} - {float(ci[1]):.4g}",
                        "" if not span else f"{float(span[0]):.3g} - {float(span[1]):.3g}",
                        t.get("note", ""),
                    ))  # fmt: skip
        parts.append("<h3>Allan terms</h3>")
        parts.append(_table(("axis", "term", "value", "unit", "95% interval", "dominates tau (s)", "note"), rows))
        temp = st.get("temperature")
        if isinstance(temp, dict):
            parts.append("<h3>Temperature</h3>" + _pairs(sorted((k, v) for k, v in temp.items())))
    else:
        parts.append("<p>The record holds no stationary calibration.</p>")
    mp = data.record.get("multi_position")
    if isinstance(mp, dict):
        rows = []
        mp_rows: list[tuple[Any, ...]] = []
        for i, axis in enumerate("xyz"):
            mp_rows.append(
                (
                    axis,
                    f"{mp['offset_g'][i]:+.5f} &#177; {mp['offset_se_g'][i]:.5f}",
                    f"{mp['scale_error'][i]:+.5f} &#177; {mp['scale_se'][i]:.5f}",
                )
            )
        parts.append("<h3>Multi-position accelerometer fit (&#177; one standard error)</h3>")
        parts.append(_table(("axis", "offset g", "scale error"), mp_rows, ours=True))
        parts.append(
            f"<p>residual rms {_num(mp.get('residual_rms_mg'), '.3f')} mg over {len(mp.get('poses', []))} poses</p>"
        )
    return "\n".join(parts)


def _candidate_row(label: str, c: dict[str, Any]) -> tuple[Any, ...]:
    windows = f"{c.get('gyro_median_len')}/{c.get('gyro_avg_len')}/{c.get('accel_median_len')}/{c.get('accel_avg_len')}"
    return (
        label,
        c.get("cf_b"),
        windows,
        c.get("fusion", 0),
        c.get("sigma_pitch_deg"),
        c.get("sigma_roll_deg"),
        c.get("tracking_deg"),
        c.get("settling_s"),
        1000.0 * float(c.get("gyro_delay_s", 0.0)),
        1000.0 * float(c.get("accel_delay_s", 0.0)),
    )


def _tuning(data: ReportData) -> str:
    t = data.record.get("tuning")
    if not isinstance(t, dict):
        return "<p>Not tuned.</p>"
    rows = [_candidate_row(k, t[k]) for k in ("paper", "winner") if isinstance(t.get(k), dict)]
    headers = (
        "", "b", "windows g-med/g-avg/a-med/a-avg", "fusion", "sigma pitch deg", "sigma roll deg", "tracking deg",
        "drift recovery / settling s", "gyro delay ms", "accel delay ms",
    )  # fmt: skip
    budgets = t.get("budgets", {})
    return (
        f"<p>Objective: {_e(t.get('objective', '?'))}; {_num(t.get('combinations'))} combinations of "
        f"{_e(t.get('capture', '?'))} in {_num(float(t.get('seconds', 0.0)), '.1f')} s. Budgets: "
        f"{_e(', '.join(f'{k} {v}' for k, v in budgets.items()))}.</p>"
        + _table(headers, rows)
        + f"<p>Why: {_e(t.get('why', ''))}</p><p>Calibration used: {_e(t.get('source_of_calibration', '?'))}</p>"
    )


def _parameters(data: ReportData) -> str:
    params = data.record.get("parameters", {})
    if not params:
        return "<p>The record holds no parameters.</p>"
    return _table(("parameter", "value"), sorted(params.items()))


def _pushes(data: ReportData) -> str:
    if not data.pushes:
        return f"<p>No pushes logged ({_e(data.push_log)}).</p>"
    keys: list[str] = []
    for entry in data.pushes:
        keys += [k for k in entry if k not in keys]
    rows = [[_short(entry.get(k, "")) for k in keys] for entry in data.pushes]
    return f"<p>From {_e(data.push_log)}.</p>" + _table(keys, rows)


def _short(value: Any) -> Any:
    if isinstance(value, list) and all(isinstance(v, dict) and {"name", "new"} <= v.keys() for v in value):
        return "; ".join(f"{v['name']} {_num(v.get('old'))} -> {_num(v['new'])}" for v in value)
    if isinstance(value, (dict, list)):
        import json  # noqa: PLC0415

        return json.dumps(value, sort_keys=True)
    return value


def _notes(data: ReportData) -> str:
    if not data.notes:
        return "<p>None.</p>"
    return "<ul>" + "".join(f'<li class="note">{_e(n)}</li>' for n in data.notes) + "</ul>"


def page(data: ReportData, figures: Sequence[Figure]) -> str:
    """The whole page as HTML text."""
    board = data.record.get("board", "?")
    uid = data.record.get("device_uid", "?")
    made = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    body = [
        _section("device", "Device", _device(data)),
        _section("capture", "Capture", _capture(data)),
        _section("figures", "Figures", _figures(figures)),
        _section("calibration", "Calibration", _calibration(data)),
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
