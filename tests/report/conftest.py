"""Every kind of record the calibrate workflow writes, made with the real CLI from sample_logs/, and the
report pages of each (with and without its capture), made once per test run and shared by the page's tests
(tests/report/test_report_kinds.py) and the browser's (tests/report/test_browser.py)."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.conftest import hilstation
from tests.report.browser import Browser
from tests.sample_logs import MPU_10MIN, PAPER_10MIN, PAPER_FAULTS, PAPER_TUMBLE, SAMPLE_LOGS, XSENS


@dataclass(frozen=True)
class Kind:
    """steps: CLI commands run in the kind's folder ({dir} is that folder), each must succeed, but a step
    ending in "!fail" must fail (a push cut off by the simulated board: a failed line in the push log).
    record: the record they leave (relative to the folder; a glob matching one file). capture/report: what
    `report --capture` gets."""

    steps: tuple[tuple[str, ...], ...]
    record: str
    capture: Path | str  # a str: in the kind's folder, made by a step
    report: tuple[str, ...] = ()


def _board(name: str, extra: str = "") -> str:
    return f"sim://?speed=max&flash={{dir}}/{name}.flash{extra}"


PAPER = str(PAPER_10MIN)
# a short chamber run (14 -> 26 -> 14 degC at 1.7 degC/min: enough for --thermal), then the board compensated with
# its fit warming past the calibrated range (THERMAL_CLIPPED samples in that capture)
_THERMAL = "profile=itg3200-adxl345&thermal="
_CHAMBER = f"sim://?{_THERMAL}14@0,26@7m,14@14m&speed=max&flash=none"
_SIX_FACES = "sim://?profile=paper&seed=5&speed=max&flash=none&motion=tumble:dwell=8,move=3,poses=6"
_PUSHES: tuple[tuple[str, ...], ...] = (
    ("push", "--port", _board("b"), "r.json", "--save", "--root", "{dir}"),
    ("push", "--port", _board("b"), "--rollback", "--no-save", "--root", "{dir}"),
    ("push", "--port", _board("b"), "--rollback", "--root", "{dir}"),
    ("push", "--port", _board("b"), "r.json", "--root", "{dir}"),
    ("push", "--port", _board("b", "&unplug_on=PARAM_SET:3:1"), "r.json", "--save", "--root", "{dir}", "!fail"),
)

KINDS: dict[str, Kind] = {
    "stationary": Kind((("calibrate", PAPER, "--out", "r.json"),), "r.json", PAPER_10MIN),
    "stationary-kalibr": Kind(
        (("calibrate", PAPER, "--out", "r.json", "--kalibr", "imu.yaml"),), "r.json", PAPER_10MIN
    ),
    "upside-down": Kind(
        (("calibrate", str(MPU_10MIN), "--up=-z", "--out", "r.json"),), "r.json", MPU_10MIN, ("--up=-z",)
    ),
    "x-up": Kind(
        (("calibrate", str(SAMPLE_LOGS / "mpu6050-x-up.mcap"), "--up=+x", "--out", "r.json"),),
        "r.json",
        SAMPLE_LOGS / "mpu6050-x-up.mcap",
        ("--up=+x",),
    ),
    "y-down": Kind(
        (("calibrate", str(SAMPLE_LOGS / "mpu6050-y-down.mcap"), "--up=-y", "--out", "r.json"),),
        "r.json",
        SAMPLE_LOGS / "mpu6050-y-down.mcap",
        ("--up=-y",),
    ),
    "faults": Kind((("calibrate", str(PAPER_FAULTS), "--out", "r.json"),), "r.json", PAPER_FAULTS),
    # the README's: 38 poses of a real Xsens
    "tumble": Kind((("calibrate", str(XSENS), "--tumble", "--out", "r.json"),), "r.json", XSENS, ("--tumble",)),
    "tumble-12-poses": Kind(
        (("calibrate", str(PAPER_TUMBLE), "--tumble", "--out", "r.json"),), "r.json", PAPER_TUMBLE, ("--tumble",)
    ),
    # the TUI's guided tumble: the six faces up (which cannot tell misalignment), recorded from the board,
    # fitted by the same workflow into the board's default record, calibration/<uid>.json
    "guided-tumble": Kind(
        (
            ("capture", "--port", _SIX_FACES, "--duration", "66s", "--out", "six.mcap"),
            ("calibrate", "six.mcap", "--tumble"),
        ),
        "calibration/*.json",
        "six.mcap",
        ("--tumble",),
    ),
    "tumble-tuned": Kind(
        (("calibrate", str(XSENS), "--tumble", "--out", "r.json"), ("tune", PAPER, "--record", "r.json")),
        "r.json",
        XSENS,
        ("--tumble",),
    ),
    "tuned": Kind(
        (("calibrate", PAPER, "--out", "r.json"), ("tune", PAPER, "--record", "r.json")), "r.json", PAPER_10MIN
    ),
    "thermal": Kind(
        (
            ("capture", "--port", _CHAMBER, "--duration", "14m", "--out", "chamber.mcap", "--quiet"),
            ("calibrate", "chamber.mcap", "--thermal", "--out", "r.json"),
            ("push", "--port", _board("b", "&profile=itg3200-adxl345"), "r.json", "--save", "--root", "{dir}"),
            (
                "capture",
                "--port",
                _board("b", f"&{_THERMAL}20@0,30@3m"),
                "--duration",
                "4m",
                "--out",
                "hot.mcap",
                "--quiet",
            ),
        ),
        "r.json",
        "hot.mcap",
    ),
    # both fits in one record, tuned, pushed, and a push log that began with an older hilstation's lines
    "everything": Kind(
        (
            ("calibrate", str(PAPER_TUMBLE), "--tumble", "--out", "r.json"),
            ("calibrate", PAPER, "--out", "r.json"),
            ("tune", PAPER, "--record", "r.json"),
            *_PUSHES,
        ),
        "r.json",
        PAPER_10MIN,
    ),
}

# a push log line as hilstation wrote it before it logged "saved" and each change's old bits
_OLD_LINE = {
    "changes": [{"name": "cf_b", "new": 0.9900000095367432, "new_bits": "0x3F7D70A4", "old": 0.9850000143051147}],
    "outcome": "ok",
    "port": "/dev/ttyACM0",
    "rollback": False,
    "snapshot": "calibration/snapshots/c2d34cdf0d5e90dc76b8cf08021df811/20260101T000000.000000000Z-before-push.json",
    "source": "calibration/c2d34cdf0d5e90dc76b8cf08021df811.json",
    "utc": "2026-01-01T00:00:00Z",
}


def _make(kind: Kind, folder: Path) -> Path:
    folder.mkdir(parents=True)
    for step in kind.steps:
        must_fail = step[-1] == "!fail"
        args = [a.replace("{dir}", str(folder)) for a in (step[:-1] if must_fail else step)]
        proc = hilstation(*args, cwd=folder)
        assert (proc.returncode != 0) == must_fail, (args, proc.stdout, proc.stderr)
    logs = list(folder.glob("snapshots/*/push-log.jsonl"))
    if logs and "everything" in folder.name:
        old = json.dumps(_OLD_LINE, sort_keys=True)
        logs[0].write_text(old + "\n" + logs[0].read_text())
    (record,) = folder.glob(kind.record)
    return record


@dataclass(frozen=True)
class Page:
    kind: str
    with_capture: bool
    record: Path
    html: Path
    stderr: str


class Pages:
    """The records and their pages, made when first asked for."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._records: dict[str, Path] = {}
        self._pages: dict[tuple[str, bool], Page] = {}

    def record(self, kind: str) -> Path:
        if kind not in self._records:
            self._records[kind] = _make(KINDS[kind], self.root / kind)
        return self._records[kind]

    def page(self, kind: str, with_capture: bool) -> Page:
        key = (kind, with_capture)
        if key not in self._pages:
            record = self.record(kind)
            k = KINDS[kind]
            out = self.root / f"{kind}{'-capture' if with_capture else ''}.html"
            folder = self.root / kind
            capture = folder / k.capture if isinstance(k.capture, str) else k.capture
            extra = ("--capture", str(capture), *k.report) if with_capture else ()
            proc = hilstation("report", str(record), *extra, "-o", str(out), "--root", str(folder), cwd=folder)
            assert proc.returncode == 0, proc.stderr
            self._pages[key] = Page(kind, with_capture, record, out, proc.stderr)
        return self._pages[key]


def same_worker(kind: str) -> pytest.MarkDecorator:
    """The xdist group of every test that reads a kind's pages: the session fixture below makes each page once
    a worker, and a page is 5-20 s of CLI runs (a capture, calibrate, tune, push), so each kind's tests share
    one worker rather than each worker making the page again."""
    return pytest.mark.xdist_group(f"report-{kind}")


@pytest.fixture(scope="session")
def pages(tmp_path_factory: pytest.TempPathFactory) -> Pages:
    return Pages(tmp_path_factory.mktemp("report-kinds"))


@pytest.fixture(scope="session")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Browser]:
    """One headless Chromium a test worker, for every page it renders."""
    shown = Browser(tmp_path_factory.mktemp("chromium-profile"))
    yield shown
    shown.close()
