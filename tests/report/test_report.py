"""`hilstation report`: the page of a board calibrated, tuned and pushed from the real CLI, checked for every
section, every figure (embedded PNGs that decode), the tables' units and intervals, and the push history."""

from __future__ import annotations

import base64
import re
import struct
from html.parser import HTMLParser
from pathlib import Path

import pytest

from hilstation.report.page import SECTIONS
from tests.conftest import SUMMARY, hilstation
from tests.sample_logs import PAPER_10MIN

pytestmark = pytest.mark.xdist_group("report")  # one worker: its board's capture and record, made once


class _Page(HTMLParser):
    """The page's section ids, headings, images and table cells."""

    def __init__(self) -> None:
        super().__init__()
        self.sections: list[str] = []
        self.images: list[str] = []
        self.headers: list[str] = []
        self.cells: list[str] = []
        self._in: str | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "section":
            self.sections.append(str(a.get("id")))
        elif tag == "img":
            self.images.append(str(a.get("src")))
        elif tag in ("th", "td"):
            self._in = tag

    def handle_endtag(self, tag: str) -> None:
        if tag in ("th", "td"):
            self._in = None

    def handle_data(self, data: str) -> None:
        if self._in == "th":
            self.headers.append(data)
        elif self._in == "td":
            self.cells.append(data)


@pytest.fixture(scope="module")
def board(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A record calibrated and tuned from the paper's ten minutes and pushed to a simulated board."""
    root = tmp_path_factory.mktemp("board")
    record = root / "paper.json"
    for args in (
        ("calibrate", str(PAPER_10MIN), "--out", str(record)),
        ("tune", str(PAPER_10MIN), "--record", str(record)),
        (
            "push",
            "--port",
            f"sim://?speed=max&flash={root / 'board.flash'}",
            str(record),
            "--save",
            "--root",
            str(root),
        ),
    ):
        proc = hilstation(*args, cwd=root)
        assert proc.returncode == 0, proc.stderr
    return record


@pytest.mark.slow
def test_the_page_holds_every_section_figure_table_and_push(board: Path, tmp_path: Path) -> None:
    out = tmp_path / "report.html"
    figs = tmp_path / "figs"
    proc = hilstation(
        "report", str(board), "--capture", str(PAPER_10MIN), "-o", str(out), "--figures", str(figs), cwd=board.parent
    )
    assert proc.returncode == 0, proc.stderr
    text = out.read_text()
    page = _Page()
    page.feed(text)
    assert page.sections == list(SECTIONS)
    # every figure, embedded: the two Allan deviations, the paper's 4-6, the tuned frequency response
    assert len(page.images) == 6
    for src in page.images:
        png = base64.b64decode(src.removeprefix("data:image/png;base64,"))
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", png[16:24])[0] == 1400
    assert {p.name for p in figs.iterdir()} == {
        f"{n}.{e}"
        for n in ("allan-gyro", "allan-accel", "fig4-rate", "fig5-drift", "fig6-angles", "tune-response")
        for e in ("png", "svg")
    }
    assert 'src="http' not in text and "<link" not in text  # self-contained
    # the tables, with their units and intervals
    headers = " ".join(page.headers)
    for unit in (
        "bias deg/s (95%)",
        "sigma deg/s",
        "ARW deg/\u221ah (95% interval)",
        "VRW m/s/\u221ah (95% interval)",
        "sigma pitch deg",
    ):
        assert unit in headers, unit
    assert re.search(r"\+?-?0\.00\d+ \u00b1 0\.00\d+", " ".join(page.cells))  # bias with its half-width
    assert re.search(r"0\.29\d\d \(0\.2\d+ to 0\.2\d+\)", " ".join(page.cells))  # ARW near the paper's board, interval
    assert "mbed-LPC1768-sim" in page.cells and "ITG3200" in " ".join(page.cells)
    # the tuning and the push: the winner's b went to the board
    assert "winner" in page.cells and "ok" in page.cells
    assert re.search(r"cf_b 0\.985 \u2192 0\.99\d", " ".join(page.cells))
    SUMMARY.append(f"report of the paper's 10 min with every figure: {len(text.encode()) / 1e6:.2f} MB")


@pytest.mark.slow
def test_without_a_capture_the_page_shows_what_the_record_holds_and_says_what_is_missing(
    board: Path, tmp_path: Path
) -> None:
    out = tmp_path / "r.html"
    proc = hilstation("report", str(board), "-o", str(out), "--root", str(tmp_path / "nowhere"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    page = _Page()
    page.feed(out.read_text())
    assert page.sections == list(SECTIONS)
    assert len(page.images) == 3  # the Allan deviations from the record's curves, the frequency response
    notes = out.read_text().split('id="notes"')[1]
    assert "--capture" in notes and "no pushes logged" in notes


def test_a_record_that_is_not_one_is_refused_in_one_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2]")
    proc = hilstation("report", str(bad), "-o", str(tmp_path / "r.html"), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert not (tmp_path / "r.html").exists()
