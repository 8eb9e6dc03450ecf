"""The report as one self-contained HTML page: inline style, the figures as embedded PNG (the SVG files are
kept beside it on request), every table with its units. Sections, in order: device, capture, figures,
calibration (gyro, accelerometer, Allan terms, temperature, multi-position), tuning, parameters, push history,
notes. Every value comes from the record, the capture's summary or the push log; nothing is computed here."""

from __future__ import annotations

import base64
import contextlib
import html
import re
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import PurePath
from typing import Any

from hilstation import __version__
from hilstation.bench.report import ReportData
from hilstation.plots.render import Figure
from hilstation.protocol import PARAMS_BY_NAME
from hilstation.protocol.messages import SensorPart
from hilstation.protocol.paramspec import format_bits
from hilstation.report.text import MISSING, number, param_unit, param_value, plain

SECTIONS = ("device", "capture", "figures", "calibration", "tuning", "parameters", "pushes", "notes")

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
            if isinstance(cell, Html):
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
    rows: list[tuple[str, Any]] = [("board", r.get("board")), ("device uid", r.get("device_uid"))]
    if data.capture is not None:
        d = data.capture["device"]
        rows += [
            ("firmware", _version(d, "fw_major", "fw_minor", "fw_patch")),
            ("protocol", _version(d, "proto_major", "proto_minor")),
            ("gyro", f"{_part(d.get('gyro_part'))}, {_scale(d.get('gyro_lsb_per_dps'))} LSB/(deg/s)"),
            ("accelerometer", f"{_part(d.get('accel_part'))}, {_scale(d.get('accel_lsb_per_g'))} LSB/g"),
        ]
    rows += [
        ("record", _long(data.record_path)),
        ("record updated (UTC)", r.get("updated_utc")),
        ("parameter schema", r.get("parameter_schema_hash")),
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


def _source(src: Mapping[str, Any]) -> str:
    """Where a section of the record came from (calibrate's meta), each field named in words."""
    known = dict(_SOURCE_LABELS)
    rows: list[tuple[str, Any]] = [
        (label, plain(src.get(key), missing="no") if key == "truncated" else src.get(key))
        for key, label in _SOURCE_LABELS
        if key in src
    ]
    rows = [(k, _long(v) if k == "capture" else v) for k, v in rows]
    rows += [(k, _long(v)) for k, v in sorted(src.items()) if k not in known]
    return _pairs(rows)


def _capture(data: ReportData) -> str:
    info = data.capture
    if info is None:
        text = "<p>No capture given.</p>"
        for key, what in (("stationary", "stationary estimates"), ("multi_position", "multi-position fit")):
            section = data.record.get(key)
            src = section.get("source") if isinstance(section, dict) else None
            if isinstance(src, dict):
                text += f"<p>The record's {what} came from:</p>" + _source(src)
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
    if info.get("truncated"):
        rows.append(("note", info["truncated"]))
    params = info.get("parameters", {})
    if not params:
        return _pairs(rows) + "<p>The capture holds no board parameters (an imported recording has none).</p>"
    return _pairs(rows) + "<p>The board's parameters at the start of the capture:</p>" + _params_table(params)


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
    """A term's value and its 95% interval, in the table's unit (factor from the record's)."""
    if not term or term.get("value") is None:
        return "not reached"
    value = float(term["value"]) * factor
    ci = term.get("ci95")
    if ci:
        return (
            f"{number(value, '.4g')} ({number(float(ci[0]) * factor, '.4g')} to {number(float(ci[1]) * factor, '.4g')})"
        )
    return number(value, ".4g")


def _pm(values: Any, errors: Any, i: int, unit: str = "") -> Html:
    """values[i] +- errors[i] (5 decimals), or "not determined" where the record holds none."""
    try:
        v, e = float(values[i]), float(errors[i])
    except (TypeError, ValueError, IndexError, KeyError):
        return Html("not determined")
    return Html(f"{v:+.5f} &#177; {e:.5f}{unit}")


def _at(values: Any, i: int) -> Any:
    try:
        return values[i]
    except (TypeError, IndexError, KeyError):
        return None


def _temperature(temp: Mapping[str, Any]) -> str:
    rows: list[tuple[str, Any]] = []
    lo_hi = temp.get("range_degc")
    if isinstance(lo_hi, (list, tuple)) and len(lo_hi) == 2:
        rows.append(("range degC", f"{plain(lo_hi[0], spec='.2f')} to {plain(lo_hi[1], spec='.2f')}"))
    slope, ci = temp.get("slope_dps_per_degc"), temp.get("slope_ci95_dps_per_degc")
    if isinstance(slope, (list, tuple)):
        for i, axis in enumerate("xyz"):
            value = f"{_e(plain(_at(slope, i), spec='+.3g'))} &#177; {_e(plain(_at(ci, i), spec='.2g'))}"
            rows.append((f"gyro {axis} bias slope deg/s/degC (95%)", Html(value)))
    elif slope is not None:
        rows.append(("gyro bias slope deg/s/degC", plain(slope, spec=".3g")))
    if temp.get("note"):
        rows.append(("note", temp["note"]))
    return "<h3>Temperature</h3>" + _pairs(rows)


def _stationary(st: Mapping[str, Any]) -> list[str]:
    parts = [f"<p>Still stretches used: {number(float(st.get('duration_s', 0.0)), '.1f')} s.</p>"]
    gyro = st.get("gyro", {})
    rows: list[tuple[Any, ...]] = []
    for axis in "xyz":
        g = gyro.get(axis, {})
        terms = g.get("allan_terms", {})
        rows.append(
            (
                axis,
                _pm([g.get("bias_dps")], [g.get("bias_ci95_dps")], 0),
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
        "ARW deg/&#8730;h (95% interval)", "bias instability deg/h (95% interval)",
        "RRW deg/h/&#8730;h (95% interval)",
    )  # fmt: skip
    parts.append(_table(headers, rows))
    accel = st.get("accel", {})
    single = st.get("accel_single_position", {})
    offsets = single.get("offset_g")
    rows = []
    for i, axis in enumerate("xyz"):
        a = accel.get(axis, {})
        terms = a.get("allan_terms", {})
        offset = _at(offsets, i)
        rows.append(
            (
                axis,
                a.get("sigma_g"),
                _ci(terms.get("N"), 9.80665 * 60.0),
                _ci(terms.get("B"), 1000.0),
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
    parts.append(_table(headers, rows))
    parts.append(
        "<p>Pitch and roll from the accelerometer alone: sigma "
        f"{_e(plain(st.get('accel_pitch_sigma_deg'), spec='.4f'))} / "
        f"{_e(plain(st.get('accel_roll_sigma_deg'), spec='.4f'))} deg. Offsets {_e(single.get('note', ''))} "
        f"(up: {_e(single.get('up'))}).</p>"
    )
    rows = []
    for sensor in ("gyro", "accel"):
        for axis in "xyz":
            for name, t in st.get(sensor, {}).get(axis, {}).get("allan_terms", {}).items():
                ci = t.get("ci95")
                span = t.get("tau_range_s")
                value = t.get("value")
                rows.append((
                    f"{sensor} {axis}", name, "not reached" if value is None else value, t.get("unit", ""),
                    "" if not ci else f"{number(float(ci[0]), '.4g')} to {number(float(ci[1]), '.4g')}",
                    "" if not span else f"{number(float(span[0]), '.3g')} to {number(float(span[1]), '.3g')}",
                    plain(t.get("note"), missing=""),
                ))  # fmt: skip
    parts.append("<h3>Allan terms</h3>")
    parts.append(_table(("axis", "term", "value", "unit", "95% interval", "dominates tau (s)", "note"), rows))
    temp = st.get("temperature")
    if isinstance(temp, dict):
        parts.append(_temperature(temp))
    return parts


def _multi_position(mp: Mapping[str, Any]) -> list[str]:
    """The multi-position fit: offsets, scale errors and misalignment with their standard errors, the poses and
    residuals, what the poses could not determine. poses is a count (calib/record.py multi_record)."""
    rows = [
        (
            axis,
            _pm(mp.get("offset_g"), mp.get("offset_se_g"), i),
            _pm(mp.get("scale_error"), mp.get("scale_se"), i),
            _pm(mp.get("misalignment_deg"), mp.get("misalignment_se_deg"), i),
        )
        for i, axis in enumerate("xyz")
    ]
    poses = mp.get("poses")
    count = len(poses) if isinstance(poses, (list, tuple)) else poses
    condition = mp.get("condition")
    parts = [
        "<h3>Multi-position accelerometer fit (&#177; one standard error)</h3>",
        _table(("axis", "offset g", "scale error", "misalignment deg"), rows),
        f"<p>{_e(count)} poses; residual |a| &#8722; 1 g: rms {_e(plain(mp.get('residual_rms_mg'), spec='.3f'))} mg, "
        f"largest {_e(plain(mp.get('residual_max_mg'), spec='.3f'))} mg (before the fit: rms "
        f"{_e(plain(mp.get('residual_before_rms_mg'), spec='.3f'))} mg); condition number of the fit "
        f"{_e('infinite (poorly posed)' if condition is None else plain(condition, spec='.3g'))}.</p>",
    ]
    notes = mp.get("notes") or []
    if notes:
        parts.append("<ul>" + "".join(f'<li class="note">{_e(n)}</li>' for n in notes) + "</ul>")
    return parts


def _calibration(data: ReportData) -> str:
    st = data.record.get("stationary")
    parts = _stationary(st) if isinstance(st, dict) else ["<p>The record holds no stationary calibration.</p>"]
    mp = data.record.get("multi_position")
    if isinstance(mp, dict):
        parts += _multi_position(mp)
    return "\n".join(parts)


def _candidate_row(label: str, c: dict[str, Any]) -> tuple[Any, ...]:
    windows = "/".join(
        plain(c.get(k)) for k in ("gyro_median_len", "gyro_avg_len", "accel_median_len", "accel_avg_len")
    )
    settling = c.get("settling_s")
    return (
        label,
        Html(_e(param_value("cf_b", c.get("cf_b")))),
        windows,
        c.get("fusion", 0),
        Html(_e(plain(c.get("sigma_pitch_deg"), spec=".4f"))),
        Html(_e(plain(c.get("sigma_roll_deg"), spec=".4f"))),
        Html(_e(plain(c.get("tracking_deg"), spec=".4f"))),
        Html("not reached" if settling is None else _e(plain(settling, spec=".3g"))),
        Html(number(1000.0 * float(c.get("gyro_delay_s", 0.0)), ".3g")),
        Html(number(1000.0 * float(c.get("accel_delay_s", 0.0)), ".3g")),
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
    budget_text = ", ".join(f"{k} {plain(v, missing='none', spec='.4g')}" for k, v in budgets.items())
    return (
        f"<p>Objective: {_e(t.get('objective'))}; {_e(t.get('combinations'))} combinations of "
        f"{_e(t.get('capture'))} in {number(float(t.get('seconds', 0.0)), '.1f')} s. Budgets: "
        f"{_e(budget_text)}.</p>"
        + _table(headers, rows)
        + f"<p>Why: {_e(t.get('why', ''))}</p><p>Calibration used: {_e(t.get('source_of_calibration'))}</p>"
    )


def _parameters(data: ReportData) -> str:
    params = data.record.get("parameters", {})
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
