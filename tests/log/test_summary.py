"""`hilstation info` from a finished capture's summary equals the figures computed from its samples."""

from __future__ import annotations

from pathlib import Path

import pytest

from hilstation.cli.main import main
from hilstation.log.reader import load_capture
from hilstation.log.summary import _from_summary, capture_info, summarise

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def faulty_capture(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two minutes through a corrupting link with an outage: gaps, an outage, link errors."""
    out = tmp_path_factory.mktemp("cap") / "faulty.mcap"
    port = "sim://?speed=max&seed=3&corrupt=2e-4&disconnect=50:5"
    assert main(["capture", "--port", port, "--duration", "2m", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.parametrize("name", ["paper-10min.mcap", "paper-faults.mcap", "mpu6050-10min.mcap"])
def test_the_summary_gives_what_the_samples_give(name: str) -> None:
    path = ROOT / "sample_logs" / name
    fast = _from_summary(path)
    full = summarise(load_capture(path))
    if fast is None:  # an imported file has no capture summary: info loads it
        assert load_capture(path).meta("hilstation.summary") == {}
        return
    if full["restarts"]:  # the samples' clocks leave out the step into each new boot; the run time does not
        assert 0 < fast["duration_s"] - full["duration_s"] <= full["restarts"] * 0.0100001
        assert fast["rate_hz"] == pytest.approx(100.0, abs=1e-9)
        fast = fast | {k: full[k] for k in ("duration_s", "rate_hz")}
    assert fast == full


def test_the_summary_gives_what_the_samples_give_with_gaps_and_an_outage(faulty_capture: Path) -> None:
    fast = _from_summary(faulty_capture)
    assert fast is not None and fast["gaps"] > 0 and len(fast["outages"]) == 1
    assert fast == summarise(load_capture(faulty_capture))


def test_a_capture_that_did_not_finish_is_read_from_its_samples(faulty_capture: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(faulty_capture.read_bytes()[: faulty_capture.stat().st_size * 2 // 3])
    assert _from_summary(cut) is None
    info = capture_info(cut)
    assert info["truncated"] and info["samples"] == load_capture(cut).samples.size > 0
