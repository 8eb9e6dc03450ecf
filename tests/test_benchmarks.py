"""The benchmarks run and print their figures (their numbers are read by people, not asserted here)."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT, SUMMARY

# each in its own interpreter; one after another on one worker: they time things, and two at once would time
# each other (bench_allan and bench_scale also make benchmarks/.cache's captures)
pytestmark = [pytest.mark.benchmark, pytest.mark.xdist_group("benchmarks")]


def run(script: str, *args: str) -> str:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *args],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def _ratio(pattern: str, out: str) -> float:
    m = re.search(pattern + r".*?ratio\s+([\d.]+)x", out)
    assert m, out
    return float(m.group(1))


def test_bench_load_prints_ratios() -> None:
    out = run("bench_load.py", "--quick", "--repeats", "1")
    # the quick mode checks that the loader stays ahead, not by how much: an idle machine measures 7x and 16x, a
    # full run 20x and more, and one quick run beside two busy test workers 3.3x (the real-time layout's chunks go
    # through the unpacker's thread, which the load slows most)
    ratios = re.findall(r"mcap iter_messages \(iterate only\).*?ratio\s+([\d.]+)x", out)
    assert len(ratios) == 2 and min(float(r) for r in ratios) > 1.5, out  # both layouts
    SUMMARY.extend(f"benchmark (quick): {line}" for line in out.strip().splitlines())


def test_bench_capture_prints_rates() -> None:
    out = run("bench_capture.py", "--quick", "--repeats", "1")
    for source in ("replay board", "hilstation sim --speed max"):
        m = re.search(rf"sustained \({source}\): \d+ samples, after start-up ([\d,]+) samples/s", out)
        assert m and int(m.group(1).replace(",", "")) > 2_000, out  # 20x the board's 100 Hz, on a busy machine
        m = re.search(rf"sustained \({source}\): .*; while streaming ([\d,]+) samples/s \(receive times", out)
        assert m and int(m.group(1).replace(",", "")) > 2_000, out
    assert re.search(r"at 100 Hz in real time: capture CPU after start-up [\d.]+% of one core", out), out
    SUMMARY.extend(f"benchmark (quick): {line}" for line in out.strip().splitlines())


def test_bench_decode_prints_ratios() -> None:
    out = run("bench_decode.py", "--quick", "--repeats", "1")
    # a full run measures 3.9x and 7.0x; the quick mode checks that the fast paths stay ahead of the old ones
    assert _ratio(r"decode: feed_blocks", out) > 1.5, out
    assert _ratio(r"write: McapWriter.add_messages", out) > 2, out
    SUMMARY.extend(f"benchmark (quick): {line}" for line in out.strip().splitlines())


def test_bench_allan_prints_ratios() -> None:
    # an hour, as a full run: six minutes (--quick) measure the FFT path in 3 ms, 1.1-2.4x ahead of the previous
    # every-tau sums on an idle machine and behind it on a busy one (0.2x seen); an hour measures 5x and more.
    # Medians of 3 (the script's default is 5): the direct sums alone are 7 s a run
    out = run("bench_allan.py", "--repeats", "3")
    assert re.search(r"allantools\.oadev\s+[\d.]+ ms\s+ratio\s+[\d.]+x\s+max rel diff [\d.e+-]+", out), out
    assert _ratio(r"allantools\.oadev", out) > 2, out  # the compiled pass against allantools
    assert _ratio(r"the previous every-tau sums", out) > 1, out
    assert _ratio(r"direct sums on every m", out) > 3, out  # every tau by FFT against direct sums
    rels = re.findall(r"max rel diff from allantools on \d+ of the taus ([\d.e+-]+)", out)
    assert len(rels) == 2 and max(float(r) for r in rels) < 1e-9, out  # the every-tau sums, and the curves
    assert re.search(r"calibrate of [\d.]+ h of the paper board \(load \+ every estimate \+ record\): [\d.]+ s", out)
    SUMMARY.extend(f"benchmark: {line}" for line in out.strip().splitlines())


def test_bench_tune_prints_ratios() -> None:
    out = run("bench_tune.py", "--quick")
    assert re.search(r"grid: \d+ combinations", out), out
    assert re.search(r"streamed \(2 processes\)\s+[\d.]+ s\s+peak\s+\d+ MB", out), out
    ratios = r"9166412 \(2 processes\)\s+[\d.]+ s\s+peak\s+\d+ MB\s+time ratio\s+[\d.]+x\s+peak ratio\s+[\d.]+x"
    assert re.search(ratios, out), out
    assert re.search(r"straightforward loop.*ratio\s+[\d.]+x", out), out
    SUMMARY.extend(f"benchmark (quick): {line}" for line in out.strip().splitlines())


def test_bench_startup_prints_ratios() -> None:
    out = run("bench_startup.py", "--quick", "--repeats", "3")
    for name in ("--version", "--help", "info"):
        assert re.search(rf"hilstation {name}\s+[\d.]+ s\s+ratio\s+[\d.]+x python -c pass", out), out
    SUMMARY.extend(f"benchmark (quick): {line}" for line in out.strip().splitlines())


def test_bench_scale_prints_time_and_peak_memory_and_their_ratios() -> None:
    out = run("bench_scale.py", "--quick", "--repeats", "1")
    for name in ("info", "calibrate"):
        assert re.search(rf"hilstation {name}\s+0\.5 h\s+[\d.]+ s\s+peak\s+\d+ MB", out), out
        assert re.search(rf"hilstation {name}\s+0\.5 h / 0\.05 h: time ratio [\d.]+x .* peak ratio [\d.]+x", out), out
    SUMMARY.extend(f"benchmark (quick): {line}" for line in out.strip().splitlines())


def test_bench_view_prints_ratios() -> None:
    out = run("bench_view.py", "--quick", "--repeats", "1")
    assert re.search(r"whole capture\s+downsampled, clipped\s+[\d.]+ ms\s+ratio\s+[\d.]+x", out), out
    assert re.search(r"10 s\s+every point \(baseline\)\s+[\d.]+ ms\s+ratio\s+1\.00x", out), out


def test_bench_emu_prints_ratios() -> None:
    out = run("bench_emu.py", "--quick", "--repeats", "1")
    ratios = re.findall(r"(stream off \(no host\)|streaming into a capture)\s+ratio ([\d.]+)x real time", out)
    assert [name for name, _ in ratios] == ["stream off (no host)", "streaming into a capture"], out
    # an idle machine measures 7x and 2x; beside two busy test workers the stream may fall to about real time, and
    # with a CI run and two benchmarks beside it to 0.50x (seen): the floor says the emulator runs, not how fast
    assert all(float(r) > 0.25 for _, r in ratios), out
    SUMMARY.extend(f"benchmark (quick): {line}" for line in out.strip().splitlines())


def test_bench_history_prints_medians_and_row_counts() -> None:
    out = run("bench_history.py", "--quick", "--repeats", "3")
    assert re.search(r"board history \(SQLite\), 100 boards, 2,000 calibrations; medians of 3", out), out
    m = re.search(r"boards\s+([\d.]+) ms  100 boards  ratio\s+[\d.]+x", out)
    assert m and float(m.group(1)) < 300, out  # the 0.3 s, here on a tenth of the boards
    assert re.search(r"history UID\s+[\d.]+ ms  20 calibrations of one board", out), out
    SUMMARY.extend(f"benchmark (quick): {line}" for line in out.strip().splitlines())
