"""The report's thermal calibration (issue 35): a record with a thermal section gets a "Thermal calibration"
section after the calibration (the run, whether the parameters turn the compensation on and with this fit, each
axis's order and coefficients with their intervals, what the fit leaves and its share of the swing, the gap, the
notes escaped, both figures embedded); a record without one renders as before. The capture part says when the
board ran outside its thermal calibration (THERMAL_CLIPPED). End to end: a chamber run calibrated with --thermal,
pushed, and a warm-up past its range captured from the compensated board (tests/report/conftest.py's "thermal")."""

from __future__ import annotations

import base64
import dataclasses
import re
import struct
from pathlib import Path
from typing import Any

import pytest

from hilstation.bench.report import ReportData
from hilstation.calib.record_model import CalibrationRecord
from hilstation.calib.record_thermal import ThermalSection
from hilstation.plots.thermal import SIZE
from hilstation.report.figures import render_thermal
from hilstation.report.page import CAPTURE_RANGE_CHANGES, SECTIONS, measured, page, sections
from tests.plots.thermal_data import chamber_section
from tests.report.conftest import Pages, same_worker
from tests.report.test_report_kinds import _parse, repr_like

pytestmark = pytest.mark.xdist_group("thermal-report")  # one worker: the chamber's fits made once

HOSTILE = "<script>alert('x')</script> & a <b>bold</b> claim"


@pytest.fixture(scope="module")
def section() -> ThermalSection:
    return dataclasses.replace(chamber_section(), notes=(HOSTILE,))


def _params(section: ThermalSection, **changed: float) -> dict[str, float]:
    values = {
        "thermal_enable": 1,
        "thermal_t_ref_c": section.t_ref_degc,
        "thermal_t_min_c": section.t_min_degc,
        "thermal_t_max_c": section.t_max_degc,
    }
    return {**values, **changed}


def _data(record: CalibrationRecord, capture: dict[str, Any] | None = None) -> ReportData:
    return ReportData(Path("r.json"), record, capture, None, None, "", (), Path("push-log.jsonl"), ())


def _record(section: ThermalSection | None, **params: float) -> CalibrationRecord:
    values = {} if section is None else _params(section, **params)
    return CalibrationRecord(device_uid="c2d34cdf", board="mbed-LPC1768-sim", thermal=section, parameters=values)


def _cell(value: float, half: float) -> str:
    return measured(value, half).replace(" \u00b1 ", " \u00b1\u00a0")


def _section_html(html: str, name: str) -> str:
    found = re.search(rf'<section id="{name}">.*?</section>', html, flags=re.DOTALL)
    assert found is not None, name
    return found.group(0)


def test_a_record_with_a_thermal_section_shows_its_tables_notes_and_figures(
    section: ThermalSection, tmp_path: Path
) -> None:
    data = _data(_record(section))
    figures = render_thermal(data, tmp_path)
    html = page(data, [], figures)
    parsed = _parse(html)
    assert parsed.sections == list(sections(data.record))
    assert parsed.sections.index("thermal") == parsed.sections.index("calibration") + 1
    run, gyro, accel = parsed.tables["thermal"]
    rows = {r[0]: r[1] for r in run[1:]}
    assert rows["range (degC)"] == (
        f"{section.t_min_degc:.2f} to {section.t_max_degc:.2f} ({section.range_degc:.2f} wide)"
    )
    assert rows["T_ref (degC)"] == f"{section.t_ref_degc:.4g}"
    assert rows["enough to compensate with"] == "yes"
    assert rows["the record's parameters"].startswith("turn the board's compensation on (thermal_enable 1; T_ref ")
    assert "not with this fit" not in rows["the record's parameters"]
    for table, sensor, unit in ((gyro, section.gyro, "deg/s"), (accel, section.accel, "g")):
        header, *axes = table
        assert header[2] == f"{'bias' if unit == 'deg/s' else 'reading'} at T_ref {unit} (95%)"
        assert header[3:6] == [f"c1 {unit}/degC (95%)", f"c2 {unit}/degC\u00b2 (95%)", f"c3 {unit}/degC\u00b3 (95%)"]
        assert [r[0] for r in axes] == ["x", "y", "z"]
        for row, a in zip(axes, sensor.axes, strict=True):
            assert row[1] == str(a.order) == "3"
            # each value +- its half-width, the line breaking only before the +-
            assert row[2] == _cell(a.at_ref, a.at_ref_ci95)
            assert row[3:6] == [_cell(c, h) for c, h in zip(a.coeffs, a.coeffs_ci95, strict=True)]
            assert float(row[6]) == pytest.approx(a.residual_rms, rel=5e-3)
            assert float(row[8]) == pytest.approx(100 * a.residual_max / a.raw_p2p, abs=0.051)
            assert a.gap is not None and row[10].startswith(f"{a.gap:+.3g} (")
    # the notes are the record's words, escaped: no tag of theirs reaches the page
    assert "<script>" not in html and "<b>bold" not in html
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt; &amp; a &lt;b&gt;bold&lt;/b&gt; claim" in html
    # both figures, in this section and not in the figures' (which points to them)
    thermal = _section_html(html, "thermal")
    images = re.findall(r'src="data:image/png;base64,([^"]+)"', thermal)
    assert len(images) == 2 and 'id="fig-thermal-gyro"' in thermal and 'id="fig-thermal-accel"' in thermal
    for b64 in images:
        png = base64.b64decode(b64)
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", png[16:24]) == SIZE
    assert 'href="#thermal"' in _section_html(html, "figures") and "<img" not in _section_html(html, "figures")
    assert repr_like(" ".join(parsed.text)) == []


def test_whether_the_parameters_turn_this_fits_compensation_on_is_said(section: ThermalSection) -> None:
    def said(record: CalibrationRecord) -> str:
        run = _parse(page(_data(record), [], [])).tables["thermal"][0]
        return {r[0]: r[1] for r in run[1:]}["the record's parameters"]

    assert said(_record(section, thermal_enable=0)) == "leave the board's compensation off (thermal_enable 0)"
    other = said(_record(section, thermal_t_ref_c=section.t_ref_degc + 3.0))
    assert "compensation on" in other and "not with this fit" in other
    bare = dataclasses.replace(_record(section), parameters={})
    assert said(bare).startswith("hold no thermal_enable")


def test_a_short_run_says_it_is_not_enough_and_dashes_the_coefficients_above_each_order() -> None:
    short = chamber_section(hi_degc=12.0, cool=False)
    assert not short.enough and [a.order for a in short.gyro.axes] != [3, 3, 3]
    parsed = _parse(page(_data(_record(short)), [], []))
    run, gyro, _accel = parsed.tables["thermal"]
    assert {r[0]: r[1] for r in run[1:]}["enough to compensate with"].startswith("no: ")
    for row, a in zip(gyro[1:], short.gyro.axes, strict=True):
        assert row[3 + a.order : 6] == ["\u2013"] * (3 - a.order) and "\u00b1" in row[2 + a.order]
        assert row[10] == "no overlap of 1 degC"  # heating only: no gap
    text = " ".join(parsed.text)
    assert all(note in text for note in short.notes) and repr_like(text) == []


def test_a_record_without_a_thermal_section_renders_without_one(tmp_path: Path) -> None:
    data = _data(_record(None))
    assert render_thermal(data, tmp_path) == [] and list(tmp_path.iterdir()) == []
    html = page(data, [], [])
    assert _parse(html).sections == list(SECTIONS) == list(sections(data.record))
    assert "Thermal calibration" not in html and 'href="#thermal"' not in html


def _capture_info(thermal: dict[str, Any], parameters: dict[str, Any]) -> dict[str, Any]:
    """A capture's summary (log.summary.capture_info) with its thermal part as given."""
    return {
        "file": "hot.mcap",
        "device": {"device_uid": "c2d34cdf", "gyro_part": 1, "gyro_lsb_per_dps": 14.375},
        "capture": {"label": "", "started_utc": "2026-12-25T13:38:56Z", "port": "sim://"},
        "samples": 24000,
        "rate_hz": 100.0,
        "duration_s": 240.0,
        "lost_samples": 0,
        "gaps": 0,
        "largest_gap": 0,
        "outages": [],
        "restarts": 0,
        "thermal": thermal,
        "parameters": parameters,
    }


def _capture_rows(info: dict[str, Any]) -> dict[str, str]:
    rows = _parse(page(_data(_record(None), info), [], [])).tables["capture"][0]
    return {r[0]: r[1] for r in rows[1:]}


def test_the_capture_part_says_when_the_board_ran_outside_its_thermal_calibration() -> None:
    changes: list[dict[str, Any]] = [
        {"sample_seq": 10_340 + k, "outside": k % 2 == 0, "temp_c": 25.366 + 0.01 * k} for k in range(8)
    ]
    changes[1]["temp_c"] = "<i>hot</i>"  # a damaged file's value: printed as text, escaped
    on = {"thermal_enable": 1, "thermal_t_ref_c": 19.5, "thermal_t_min_c": 13.66, "thermal_t_max_c": 25.37}
    info = _capture_info({"out_of_cal_samples": 13_438, "range_changes": changes}, on)
    rows = _capture_rows(info)
    assert rows["thermal compensation at the start"] == "on, about 19.5 degC, calibrated over 13.66 to 25.37 degC"
    lines = rows["outside the thermal calibration"].split("\n")
    assert lines[0].startswith("13438 samples flagged THERMAL_CLIPPED")
    assert lines[1] == "sample 10340: left the calibrated range at 25.37 degC"
    assert lines[2] == "sample 10341: came back into the calibrated range at <i>hot</i> degC"
    assert len(lines) == 1 + CAPTURE_RANGE_CHANGES + 1 and lines[-1].startswith("and 2 more exits and returns")
    html = page(_data(_record(None), info), [], [])
    assert "<i>hot" not in html and "&lt;i&gt;hot&lt;/i&gt;" in html
    # none flagged, compensation off: said as such, no clipped row
    rows = _capture_rows(_capture_info({"out_of_cal_samples": 0, "range_changes": []}, {"thermal_enable": 0}))
    assert rows["thermal compensation at the start"] == "off (thermal_enable 0)"
    assert "outside the thermal calibration" not in rows
    # a capture from before the thermal fields (no parameter, no thermal part): neither row
    rows = _capture_rows(_capture_info({}, {}))
    assert not {"thermal compensation at the start", "outside the thermal calibration"} & set(rows)


@pytest.mark.parametrize(
    ("value", "half", "text"),
    [
        (2.00004, 0.024, "+2.000 \u00b1 0.024"),
        (-2.7517, 0.0102, "-2.752 \u00b1 0.010"),
        (1.0694, 0.0031, "+1.0694 \u00b1 0.0031"),
        (5.754e-4, 3.6e-4, "+0.00058 \u00b1 0.00036"),
        (0.03088, 8.6e-4, "+0.03088 \u00b1 0.00086"),
        (7.884e-4, 3.1e-5, "+7.88e-04 \u00b1 0.31e-04"),
        (2.399e-5, 2.5e-6, "+2.40e-05 \u00b1 0.25e-05"),
        (-4.374e-5, 2.7e-6, "-4.37e-05 \u00b1 0.27e-05"),
        (12.5, 3.3, "+12.5 \u00b1 3.3"),
        (0.5, 0.0, "+0.5 \u00b1 0"),
    ],
)
def test_a_value_is_printed_to_its_intervals_precision(value: float, half: float, text: str) -> None:
    assert measured(value, half) == text


@pytest.mark.slow
@same_worker("thermal")
def test_the_thermal_kinds_page_says_the_clipped_samples_and_embeds_the_thermal_figures(pages: Pages) -> None:
    page_ = pages.page("thermal", True)
    assert "report written to" in page_.stderr and "7 figures" in page_.stderr  # 5 of the capture, 2 thermal
    html = page_.html.read_text()
    parsed = _parse(html)
    rows = {r[0]: r[1] for r in parsed.tables["capture"][0][1:]}
    assert rows["thermal compensation at the start"].startswith("on, about 19.")
    clipped = rows["outside the thermal calibration"]
    assert re.match(r"\d+ samples flagged THERMAL_CLIPPED", clipped) and "left the calibrated range at" in clipped
    thermal = _section_html(html, "thermal")
    assert thermal.count("<img ") == 2 and "thermal_enable 1" in thermal
    assert _section_html(html, "figures").count("<img ") == 5
    without = pages.page("thermal", False)
    assert _section_html(without.html.read_text(), "thermal").count("<img ") == 2  # from the record alone
