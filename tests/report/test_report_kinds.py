"""The report renders every kind of record the calibrate workflow writes (stationary, upside down, with faults,
tumble, both fits, kalibr, tuned or not, pushed or not, from sample_logs/), with and without its capture, and
prints what a lab keeps: words and numbers to their precision, never a Python repr; the push history in the
order a lab reads it (when, outcome, saved to flash, changes)."""

from __future__ import annotations

import base64
import json
import re
from html.parser import HTMLParser

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hilstation.calib.record_model import CalibrationRecord
from hilstation.report.page import sections
from hilstation.report.text import plain
from tests.conftest import hilstation
from tests.report.conftest import KINDS, Pages, same_worker
from tests.sample_logs import XSENS

# what a Python repr looks like in a page: words Python prints for its constants, a float with more digits
# than an f32 or a 5-digit figure holds, the brackets of a list or a dict, a constructor call, an object's id
pytestmark = pytest.mark.slow  # every kind of record made by the CLI (calibrate, tune, push), then its page


_REPRS = (
    re.compile(r"\b(None|True|False|nan|inf|NaN)\b"),
    re.compile(r"\[[^\]]*[,'\"][^\]]*\]|\[\]"),  # [1, 2], ['a'], []
    re.compile(r"\{[^}]*:[^}]*\}|\{\}"),  # {'a': 1}, {}
    re.compile(r"\b[A-Z]\w*\("),  # Strip(, Segment(, PosixPath(, Interval(
    re.compile(r"\b(np|numpy|array|dict|list|tuple|set|float64|float32|int64)\("),
    re.compile(r"<[\w.]+ object at 0x|at 0x[0-9a-f]{6,}>"),
)
_DECIMAL = re.compile(r"(?<![\w.])-?(\d+)\.(\d+)(?:e[-+]?\d+)?")


def repr_like(text: str) -> list[str]:
    """Every piece of text that looks like a Python repr (an empty list: none)."""
    found = [m.group(0) for pattern in _REPRS for m in pattern.finditer(text)]
    for m in _DECIMAL.finditer(text):
        digits = (m.group(1) + m.group(2)).lstrip("0")
        if len(digits) > 9:  # an f32 needs at most 9 significant digits; a float's repr has up to 17
            found.append(m.group(0))
    return found


class _Text(HTMLParser):
    """What a reader sees: text outside style and script, alt texts; the tables of each section as rows of
    cell texts (a <br> in a cell as a newline); the images' sources."""

    def __init__(self) -> None:
        super().__init__()
        self.text: list[str] = []
        self.sections: list[str] = []
        self.images: list[str] = []
        self.tables: dict[str, list[list[list[str]]]] = {}
        self._skip = False
        self._cell: list[str] | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self._skip = tag in ("style", "script")
        if tag == "section":
            self.sections.append(str(a.get("id")))
            self.tables[self.sections[-1]] = []
        elif tag == "img":
            self.images.append(str(a.get("src")))
            self.text.append(str(a.get("alt")))
        elif tag == "table" and self.sections:
            self.tables[self.sections[-1]].append([])
        elif tag == "tr" and self.sections:
            self.tables[self.sections[-1]][-1].append([])
        elif tag in ("td", "th"):
            self._cell = []
        elif tag == "br" and self._cell is not None:
            self._cell.append("\n")

    def handle_endtag(self, tag: str) -> None:
        self._skip = False
        if tag in ("td", "th") and self._cell is not None:
            self.tables[self.sections[-1]][-1][-1].append("".join(self._cell))
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._skip:
            return
        self.text.append(data)
        if self._cell is not None:
            self._cell.append(data)


def _parse(path: str) -> _Text:
    parsed = _Text()
    parsed.feed(path)
    return parsed


@pytest.mark.parametrize(
    "sample",
    [
        "None",
        "False",
        "True",
        "0.9850000143051147",
        "-0.003618550724637681",
        "[1, 2]",
        "['cf_b']",
        "{'a': 1}",
        "Strip([Segment('push')],12)",
        "PosixPath('x')",
        "nan",
        "array(",
        "<hilstation.x.Y object at 0x7f00aa>",
    ],
)
def test_the_repr_check_sees_a_repr(sample: str) -> None:
    assert repr_like(f"a cell with {sample} in it")


def test_the_repr_check_passes_what_the_page_prints() -> None:
    fine = (
        "ARW deg/\u221ah (95% interval) 0.2924 (0.2904 to 0.2944) deg/sqrt(s) ITG3200, 14.375 LSB/(deg/s) "
        "-0.00033795572 -1.5885e-14 cf_b 0.985 \u2192 0.995 yes (slot A, save #1) no not logged 0.027058072"
    )
    assert repr_like(fine) == []


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text("abcdxyz _-", max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text("abcd_", max_size=6), inner, max_size=4),
    max_leaves=12,
)


@given(_JSON)
def test_any_value_a_record_or_a_log_holds_prints_without_a_repr(value: object) -> None:
    assert repr_like(plain(value)) == []


@pytest.mark.parametrize(
    "with_capture", [False, pytest.param(True, marks=pytest.mark.slow)], ids=["record", "capture"]
)  # with the capture: its estimates made again and every figure drawn, 2-3 s a page
@pytest.mark.parametrize("kind", [pytest.param(kind, marks=same_worker(kind), id=kind) for kind in KINDS])
def test_every_kind_of_record_renders_every_section_without_a_repr(kind: str, with_capture: bool, pages: Pages) -> None:
    page = pages.page(kind, with_capture)
    html = page.html.read_text()
    parsed = _parse(html)
    record = json.loads(page.record.read_text())
    assert parsed.sections == list(sections(CalibrationRecord.from_json(record, source=str(page.record))))
    assert ("thermal" in parsed.sections) == (record.get("thermal") is not None)
    for src in parsed.images:
        assert base64.b64decode(src.removeprefix("data:image/png;base64,"))[:8] == b"\x89PNG\r\n\x1a\n"
    text = " ".join(parsed.text)
    assert repr_like(text) == [], kind
    if "multi_position" in record:  # the fit's pose count and each axis with its standard error
        assert f"{record['multi_position']['poses']} poses" in text
        rows = parsed.tables["calibration"][-1]
        assert rows[0] == ["axis", "offset g", "scale error", "misalignment deg"]
        assert all(re.fullmatch(r"[+-]\d\.\d{5} \u00b1 \d\.\d{5}", c) for r in rows[1:] for c in r[1:3])
        fit = record["multi_position"]
        if fit["misalignment_deg"] is None:  # six faces: what the poses cannot tell, said in words
            assert [r[3] for r in rows[1:]] == ["not determined"] * 3
            assert all(note in text for note in fit["notes"]) and fit["notes"]
    if "stationary" not in record:
        assert "The record holds no stationary calibration." in text
    if with_capture and "stationary" in record:
        assert len(parsed.images) >= 5  # the Allan deviations and the paper's figures 4-6
    # every parameter of the record, as the board holds it: an f32 to its shortest round-trip digits
    params = {r[0]: r[1] for r in parsed.tables["parameters"][0][1:]}
    assert set(params) == set(record["parameters"])
    for name, value in record["parameters"].items():
        assert len(params[name].lstrip("-").replace(".", "").lstrip("0")) <= 9, (name, params[name])
        assert float(params[name]) == pytest.approx(value, rel=1e-6, abs=1e-12)


@same_worker("tumble")
def test_report_takes_a_tumble_capture_as_calibrate_does(pages: Pages) -> None:
    """The README's `calibrate sample_logs/xsens-multipos.mcap --tumble`, then its report with that capture:
    report --tumble, which the refusal without it points to."""
    page = pages.page("tumble", True)
    assert "report written to" in page.stderr
    proc = hilstation("report", str(page.record), "--capture", str(XSENS), "-o", str(page.html.with_suffix(".x")))
    assert proc.returncode == 2 and "use --tumble" in proc.stderr and "Traceback" not in proc.stderr
    assert not page.html.with_suffix(".x").exists()
    proc = hilstation("report", str(page.record), "--tumble", "-o", str(page.html.with_suffix(".x")))
    assert proc.returncode == 2 and "--tumble says what the --capture is" in proc.stderr


def _push_rows(pages: Pages, kind: str) -> list[dict[str, str]]:
    parsed = _parse(pages.page(kind, False).html.read_text())
    header, *rows = parsed.tables["pushes"][0]
    return [dict(zip(header, r, strict=True)) for r in rows]


@same_worker("everything")
def test_the_push_history_reads_when_outcome_saved_changes_first_to_each_values_precision(pages: Pages) -> None:
    parsed = _parse(pages.page("everything", False).html.read_text())
    header = parsed.tables["pushes"][0][0]
    assert header[:4] == ["when (UTC)", "outcome", "saved to flash", "changes (board before \u2192 pushed)"]
    rows = _push_rows(pages, "everything")
    saved = [r["saved to flash"] for r in rows]
    # the older hilstation's line, then: push --save, rollback --no-save, rollback, push, a push cut off
    assert saved[0] == "not logged"
    assert re.fullmatch(r"yes \(slot [AB], save #\d+\)", saved[1])
    assert saved[2] == "no: flash holds other values of all 11 changed parameters"
    assert re.fullmatch(r"yes \(slot [AB], save #\d+\)", saved[3])
    assert saved[4] == "no: flash holds other values of all 11 changed parameters"
    assert rows[5]["outcome"].startswith("failed: ") and saved[5] == "no"
    assert [r["kind"] for r in rows] == ["push", "push", "rollback", "rollback", "push", "push"]
    changes = rows[1]["changes (board before \u2192 pushed)"].split("\n")
    assert changes[0] == "cf_b 0.985 \u2192 0.995" and len(changes) == 11
    assert "gyro_median_len 5 \u2192 1" in changes
    assert rows[0]["changes (board before \u2192 pushed)"] == "cf_b 0.985 \u2192 0.99"  # from the old line's floats
    assert rows[1]["rollback point"].endswith("-before-push.json") and "/" not in rows[1]["rollback point"]
