"""The tuner: a known optimum on a constructed case, the budgets, and beating the paper on its own hour."""

from __future__ import annotations

import json
import struct
import threading
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from hilstation.bench.tune import TuneRequest, tune
from hilstation.filters import FilterParams, run_chain
from hilstation.tune.choice import candidate_at, choose_stationary, pareto
from hilstation.tune.counts_source import CountsInMemory
from hilstation.tune.grid import Grid
from hilstation.tune.response import crossover_hz
from hilstation.tune.search import TuneInputs, candidates, prefilter_manoeuvres, settling_s
from tests.conftest import SUMMARY, hilstation
from tests.helpers import evaluate_b
from tests.sample_logs import MPU_10MIN, PAPER_10MIN

GRID = Grid(
    b=(0.97, 0.98, 0.985, 0.99, 0.995),
    gyro_median_len=(1, 5),
    gyro_avg_len=(1, 5),
    accel_median_len=(1, 5),
    accel_avg_len=(1, 5, 9),
)


def white_record(n: int = 60_000, seed: int = 1) -> TuneInputs:
    """Level, still, white noise only: the known optimum is the most averaging the budgets allow."""
    rng = np.random.default_rng(seed)
    gyro = np.round(rng.normal(0, 0.7, (n, 3))).astype(np.int64)
    accel = np.round(np.add(rng.normal(0, 3.5, (n, 3)), [0, 0, 256])).astype(np.int64)
    return TuneInputs(CountsInMemory(gyro, accel), 0.01, 14.375, 256.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def search(inp: TuneInputs, **budgets: float):  # type: ignore[no-untyped-def]
    v = prefilter_manoeuvres(inp, GRID)
    cands = candidates([evaluate_b(v, b) for b in GRID.b], v)
    return cands, choose_stationary(cands, candidate_at(cands, 0.985, 5, 5, 5, 5), **budgets)


def test_the_metrics_match_the_chain_run_combination_by_combination() -> None:
    inp = white_record(20_000)
    cands, _ = search(inp)
    for c in cands[::17]:
        p = FilterParams(
            b=c.b,
            gyro_median_len=c.gyro_median_len,
            gyro_avg_len=c.gyro_avg_len,
            accel_median_len=c.accel_median_len,
            accel_avg_len=c.accel_avg_len,
        )
        out = run_chain(p, *inp.counts.head(inp.samples))
        assert c.sigma_pitch_deg == pytest.approx(float(np.std(out.pitch_deg.astype(np.float64))), rel=1e-4)
        assert c.sigma_roll_deg == pytest.approx(float(np.std(out.roll_deg.astype(np.float64))), rel=1e-4)


def test_known_optimum_on_white_noise() -> None:
    _, choice = search(white_record())
    w = choice.winner
    # settling grows with b, so the paper's settling budget caps b at 0.985; white noise is best averaged
    assert w.b == 0.985
    assert (w.accel_median_len, w.accel_avg_len) == (1, 9)  # delay (9 - 1) / 2 = 4 samples = the paper's 40 ms
    assert w.sigma_pitch_deg < choice.paper.sigma_pitch_deg


def test_budgets_are_honoured() -> None:
    cands, choice = search(white_record(), max_settling_s=10.0, max_delay_s=0.02)
    assert choice.winner.b == 0.995  # a loose settling budget lets b go up
    assert choice.winner.delay_s <= 0.02 + 1e-12
    eligible = [c for c in cands if c.settling_s <= 10.0 and c.delay_s <= 0.02 + 1e-12]
    assert choice.eligible == len(eligible)
    front = pareto(cands)
    assert all(
        not (o.sigma_pitch_deg < f.sigma_pitch_deg and o.settling_s <= f.settling_s and o.delay_s <= f.delay_s)
        for f in front
        for o in cands
    )


def test_settling_time_grows_with_b() -> None:
    times = [settling_s(b, 5, 5, 0.01) for b in (0.97, 0.985, 0.995)]
    assert times == sorted(times)
    tau = 0.985 * 0.01 / 0.015
    assert times[1] == pytest.approx(-tau * np.log(0.02) + 0.04, abs=0.05)  # 3.9 tau plus the pre-filter delay


@pytest.mark.slow
def test_beats_the_paper_on_a_paper_hour(paper_hour: Path, tmp_path: Path) -> None:
    cap = paper_hour
    assert hilstation("calibrate", str(cap), "--out", str(tmp_path / "rec.json")).returncode == 0
    proc = hilstation("tune", str(cap), "--record", str(tmp_path / "rec.json"), "--json")
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    w, p = r["winner"], r["paper"]
    assert r["combinations"] >= 2000 and r["objective_name"] == "tracking"
    assert w["sigma_pitch_deg"] <= p["sigma_pitch_deg"] and w["sigma_roll_deg"] <= p["sigma_roll_deg"]
    assert w["gyro_delay_s"] <= p["gyro_delay_s"] + 1e-9 and w["accel_delay_s"] <= p["accel_delay_s"] + 1e-9
    assert w["tracking_deg"] < 0.5 * p["tracking_deg"]
    record = json.loads((tmp_path / "rec.json").read_text())
    assert record["parameters"]["cf_b"] == w["cf_b"] and "gyro_bias_y_dps" in record["parameters"]
    SUMMARY.append(
        f"tune, paper hour: {r['combinations']} combinations in {r['seconds']:.1f} s; paper b 0.985 5/5/5/5 pitch "
        f"{p['sigma_pitch_deg']:.4f} deg (tracking {p['tracking_deg']:.3f}); tuned b {w['cf_b']} "
        f"{w['gyro_median_len']}/{w['gyro_avg_len']}/{w['accel_median_len']}/{w['accel_avg_len']} pitch "
        f"{w['sigma_pitch_deg']:.4f} deg (tracking {w['tracking_deg']:.3f}), drift recovery {w['settling_s']:.2f} "
        f"s (paper {p['settling_s']:.2f} s)"
    )


@pytest.mark.slow
def test_the_memory_a_tune_needs_does_not_grow_with_the_capture(paper_hour: Path, tmp_path: Path) -> None:
    """The capture is read a chunk at a time (log/counts.py), by the scan and by the search: an hour peaks
    where ten minutes do. Loading it whole, as before, added its 60 bytes a sample (22 MB an hour, 1.2 GB a
    day with what the search made of it)."""
    grid = tmp_path / "grid.toml"  # a small grid: what the search itself holds is small beside the capture
    grid.write_text(
        "b = [0.98, 0.985, 0.99]\ngyro_median_len = [1, 5]\ngyro_avg_len = [1, 5]\n"
        "accel_median_len = [1, 5]\naccel_avg_len = [1, 5]\n"
    )
    tune(TuneRequest(PAPER_10MIN, grid=grid, record=tmp_path / "warm.json", jobs=1))  # imports, compiled kernels
    peaks = []
    for capture in (PAPER_10MIN, paper_hour):
        tracemalloc.start()
        try:
            run = tune(TuneRequest(capture, grid=grid, record=tmp_path / f"{capture.stem}.json", jobs=1))
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
        assert run.summary["combinations"] == 48
        peaks.append(peak)
    short, hour = peaks
    assert hour < 1.05 * short, f"ten minutes peak {short / 2**20:.1f} MB, an hour {hour / 2**20:.1f} MB"
    SUMMARY.append(f"tune, traced peak memory: 10 min {short / 2**20:.1f} MB, 1 h {hour / 2**20:.1f} MB")


@pytest.mark.slow
def test_a_record_a_tune_wrote_is_not_taken_for_a_zero_calibration(tmp_path: Path) -> None:
    """Without a record the capture's means are the calibration, and the tune writes only the filter's
    parameters into the record it creates: tuning again must estimate them again, not read a bias of 0."""
    record = tmp_path / "rec.json"
    runs = []
    for _ in range(2):
        proc = hilstation("tune", str(PAPER_10MIN), "--record", str(record), "--json")
        assert proc.returncode == 0, proc.stderr
        runs.append(json.loads(proc.stdout))
    first, second = runs
    assert first["source_of_calibration"].startswith("no record at")
    assert (
        second["source_of_calibration"]
        == f"{record} holds no calibration: bias and offsets estimated from this capture (+z up)"
    )
    for key in ("winner", "paper"):
        assert second[key] == first[key]


@pytest.mark.slow
def test_a_caller_with_threads_tunes_in_clean_worker_processes(paper_hour: Path, tmp_path: Path) -> None:
    """A UI has threads: forking it could copy a lock one of them holds, and the search in its own thread
    waited on them for the interpreter lock at every step (73 s for an hour beside a simulated board at
    full speed). Its workers come from a fork server instead, with the same results."""
    stop = threading.Event()

    def busy() -> None:  # a thread that wants the interpreter lock all the time, as a full-speed sim does
        while not stop.is_set():
            sum(range(1000))

    spinner = threading.Thread(target=busy, daemon=True)
    spinner.start()
    try:
        threaded = tune(TuneRequest(paper_hour, record=tmp_path / "a.json", jobs=2))
    finally:
        stop.set()
        spinner.join()
    alone = tune(TuneRequest(paper_hour, record=tmp_path / "b.json", jobs=2))
    assert threaded.jobs == alone.jobs == 2
    assert [c.sigma_pitch_deg for c in threaded.candidates] == [c.sigma_pitch_deg for c in alone.candidates]
    assert [c.tracking_deg for c in threaded.candidates] == [c.tracking_deg for c in alone.candidates]
    assert threaded.chosen == alone.chosen
    SUMMARY.append(
        f"tune of an hour beside a busy thread: {threaded.summary['seconds']:.1f} s (fork server), "
        f"alone {alone.summary['seconds']:.1f} s (forked)"
    )


@pytest.mark.slow
def test_tunes_the_real_mpu6050(tmp_path: Path) -> None:
    proc = hilstation("tune", str(MPU_10MIN), "--json", "--plot", str(tmp_path / "front.png"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r["winner"]["sigma_pitch_deg"] <= r["paper"]["sigma_pitch_deg"]
    png = (tmp_path / "front.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", png[16:24]) == (1400, 900)
    assert len(png) > 30_000  # points, legend and labels, not an empty canvas
    assert (tmp_path / "front.svg").exists() and (tmp_path / "front-response.svg").exists()
    assert r["response_plot"] == str(tmp_path / "front-response.png")
    _check_response_figure(Path(r["response_plot"]))
    for entry in (r["winner"], r["paper"], *r["pareto"]):
        fr = entry["frequency_response"]
        windows = (entry["gyro_median_len"], entry["gyro_avg_len"], entry["accel_median_len"], entry["accel_avg_len"])
        assert fr["crossover_hz"] == pytest.approx(crossover_hz(entry["cf_b"], windows, r["sample_period_s"]), rel=1e-3)
        assert fr["frequencies_hz"] == sorted(fr["frequencies_hz"]) and fr["frequencies_hz"][0] == 0.01
        assert abs(fr["total_db"][0]) < 0.01  # the output follows a slow angle
        assert fr["gyro_path_db"][0] < -20 and fr["accel_path_db"][-1] < fr["gyro_path_db"][20]
    SUMMARY.append(
        f"tune, real MPU-6050 10 min: paper config pitch {r['paper']['sigma_pitch_deg']:.4f} deg, tuned "
        f"b {r['winner']['cf_b']} {r['winner']['gyro_median_len']}/{r['winner']['gyro_avg_len']}/"
        f"{r['winner']['accel_median_len']}/{r['winner']['accel_avg_len']} pitch "
        f"{r['winner']['sigma_pitch_deg']:.4f} deg ({r['margin_sigma_pitch_percent']:.1f}% lower)"
    )


def _check_response_figure(path: Path) -> None:
    """The frequency-response PNG: 1400 x 1000, with the path colours drawn where the data says. In the
    magnitude plot (top) the gyro path (blue) is far below 0 dB at the lowest frequencies (left), where the
    output (red) covers the accelerometer path at 0 dB; the accelerometer path (green) falls away above the
    crossover, 10-25 dB down at 1-3 Hz."""
    from PySide6.QtGui import QImage

    image = QImage(str(path))
    assert (image.width(), image.height()) == (1400, 1000)

    hues = {  # the figure's #1f77b4, #2ca02c and #d62728, as antialiased 2-pixel lines come out
        "blue": lambda r, g, b: b > 150 and r < 90 and g < 160,
        "green": lambda r, g, b: g > 120 and r < 90 and b < 90,
        "red": lambda r, g, b: r > 140 and g < 90 and b < 90,
    }

    def count(hue: str, xs: range, ys: range) -> int:
        """How many of the columns xs hold a pixel of this hue somewhere in the rows ys."""
        test = hues[hue]

        def hit(x: int, y: int) -> bool:
            c = image.pixelColor(x, y)
            return bool(test(c.red(), c.green(), c.blue()))

        return sum(any(hit(x, y) for y in ys) for x in xs)

    left = range(80, 300, 4)  # 0.01-0.03 Hz
    assert count("blue", left, range(200, 480)) > 40  # gyro path, about -25 dB at 0.01 Hz
    assert count("blue", left, range(40, 160)) == 0  # and nowhere near 0 dB there
    assert count("green", range(850, 1050, 4), range(150, 330)) > 40  # accelerometer path at 1-3 Hz
    assert count("red", range(80, 1300, 8), range(40, 500)) > 140  # the output, across the whole plot


@pytest.mark.slow
def test_the_tracking_objective_on_the_real_mpu6050(tmp_path: Path) -> None:
    proc = hilstation("tune", str(MPU_10MIN), "--objective", "tracking", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    w, p, budgets = r["winner"], r["paper"], r["budgets"]
    assert r["objective_name"] == "tracking" and budgets["max_settling_s"] is None  # drift recovery not budgeted
    assert budgets["max_sigma_pitch_deg"] == p["sigma_pitch_deg"] and budgets["max_gyro_delay_s"] == p["gyro_delay_s"]
    assert w["sigma_pitch_deg"] <= p["sigma_pitch_deg"] and w["sigma_roll_deg"] <= p["sigma_roll_deg"]
    assert w["gyro_delay_s"] <= p["gyro_delay_s"] + 1e-12 and w["accel_delay_s"] <= p["accel_delay_s"] + 1e-12
    assert w["tracking_deg"] < p["tracking_deg"]
    assert set(w["tracking_by_manoeuvre_deg"]) == {m["name"] for m in r["manoeuvres"]}
    assert len(w["tracking_by_noise_deg"]) == 4  # ten minutes hold four disjoint 130 s stretches of noise
