"""`hilstation calibrate` on a simulated paper hour and on the real recordings, as a user runs it."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import pytest

from tests.conftest import SUMMARY, hilstation
from tests.log.test_import import as_published
from tests.sample_logs import MPU_10MIN, XSENS

PAPER = {"gyro_sigma_dps": 0.0473, "drift_deg": 15.0, "accel_pitch_sigma_deg": 0.7872}


@pytest.mark.slow
def test_paper_hour_figures(paper_hour: Path, tmp_path: Path) -> None:
    record_path = tmp_path / "cal.json"
    kalibr = tmp_path / "imu.yaml"
    proc = hilstation("calibrate", str(paper_hour), "--out", str(record_path), "--kalibr", str(kalibr))
    assert proc.returncode == 0, proc.stderr
    assert "not reached" in proc.stdout  # rate random walk is not in reach of one hour: said, not invented
    record = json.loads(record_path.read_text())
    st = record["stationary"]
    y = st["gyro"]["y"]
    got = {
        "gyro_sigma_dps": y["sigma_dps"],
        "drift_deg": y["drift_deg"],
        "accel_pitch_sigma_deg": st["accel_pitch_sigma_deg"],
    }
    for key, paper in PAPER.items():
        assert abs(got[key] / paper - 1) < 0.10, (key, got[key])
    arw = y["arw_deg_per_sqrt_h"]
    assert arw is not None and 0.2 < arw < 0.4  # ~0.28 deg/sqrt(h) from the paper's white noise
    assert abs(y["bias_dps"] * 3600 - y["drift_deg"]) < 1e-6 * 3600  # drift = bias x 1 h: consistent units
    assert record["parameters"]["gyro_bias_y_dps"] == y["bias_dps"]
    assert y["bias_ci95_dps"] > y["bias_ci95_naive_dps"]
    text = kalibr.read_text()
    for key in (
        "accelerometer_noise_density",
        "accelerometer_random_walk",
        "gyroscope_noise_density",
        "gyroscope_random_walk",
        "update_rate: 100",
    ):
        assert key in text
    line = ", ".join(f"{k} {got[k]:.4f} (paper {v})" for k, v in PAPER.items())
    SUMMARY.append(f"calibrate, paper hour: {line}, ARW {arw:.3f} deg/sqrt(h)")


@pytest.mark.slow
def test_default_record_goes_to_calibration_by_uid(paper_hour: Path, tmp_path: Path) -> None:
    proc = hilstation("calibrate", str(paper_hour), "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    record = json.loads(proc.stdout)
    path = tmp_path / "calibration" / f"{record['device_uid']}.json"
    assert path.exists() and json.loads(path.read_text())["format"] == "hilstation.calibration"


def test_mpu6050_published_figures(tmp_path: Path) -> None:
    proc = hilstation("calibrate", str(MPU_10MIN), "--up=-z", "--out", str(tmp_path / "cal.json"))
    assert proc.returncode == 0, proc.stderr
    st = json.loads((tmp_path / "cal.json").read_text())["stationary"]
    gyro = st["gyro"]
    assert as_published([gyro[a]["bias_dps"] for a in "xyz"], ["4.53532", "0.0473246", "1.12211"])
    assert as_published([gyro[a]["sigma_dps"] for a in "xyz"], ["0.126355", "0.0912336", "0.112979"])
    assert as_published([st["accel"][a]["sigma_g"] for a in "xyz"], ["0.00312796", "0.00311681", "0.00497871"])
    mean = [o + e for o, e in zip(st["accel_single_position"]["offset_g"], (0, 0, -1), strict=True)]
    assert as_published(mean, ["0.0407945", "0.0657738", "-1.03408"])
    assert st["temperature"]["slope_dps_per_degc"] is None  # 0.47 degC of range: said, not fitted
    SUMMARY.append("calibrate, MPU-6050 10 min: gyro mean/std and accel std equal the author's published figures")


def test_xsens_multi_position(tmp_path: Path) -> None:
    proc = hilstation("calibrate", str(XSENS), "--tumble", "--out", str(tmp_path / "cal.json"))
    assert proc.returncode == 0, proc.stderr
    mp = json.loads((tmp_path / "cal.json").read_text())["multi_position"]
    assert mp["poses"] >= 12
    assert len(mp["residuals_mg"]) == mp["poses"]
    assert mp["residual_rms_mg"] < 1.0
    assert mp["residual_before_rms_mg"] > 50.0
    assert "static poses; residual" in proc.stdout
    SUMMARY.append(
        f"calibrate, Xsens tumble: {mp['poses']} poses, residual rms {mp['residual_rms_mg']:.3f} mg "
        f"(before {mp['residual_before_rms_mg']:.1f} mg), max {mp['residual_max_mg']:.3f} mg"
    )


def test_refusals_are_one_line_with_a_reason(tmp_path: Path) -> None:
    proc = hilstation("calibrate", str(XSENS), "--out", str(tmp_path / "x.json"))  # a tumble is not stationary
    assert proc.returncode == 2
    assert ("motion in" in proc.stderr or "moved throughout" in proc.stderr) and proc.stderr.count("\n") == 1
    proc = hilstation("calibrate", str(MPU_10MIN), "--tumble", "--out", str(tmp_path / "y.json"))
    assert proc.returncode == 2 and "static poses, need at least 6" in proc.stderr


FIGURES = {"allan-gyro": (1400, 900), "allan-accel": (1400, 900), "fig4-rate": (1400, 1000),
           "fig5-drift": (1400, 900), "fig6-angles": (1400, 1000)}  # fmt: skip


@pytest.mark.slow
def test_plot_writes_the_allan_and_the_papers_figures_as_png_and_svg(tmp_path: Path) -> None:
    cap = MPU_10MIN
    proc = hilstation("calibrate", str(cap), "--out", str(tmp_path / "r.json"), "--plot", str(tmp_path / "fig"))
    assert proc.returncode == 0, proc.stderr
    assert {p.name for p in (tmp_path / "fig").iterdir()} == {f"{n}.{e}" for n in FIGURES for e in ("png", "svg")}
    for name, size in FIGURES.items():
        png = (tmp_path / "fig" / f"{name}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", png[16:24]) == size, name
        assert len(png) > 30_000, name  # curves, legend and labels, not an empty canvas
        assert (tmp_path / "fig" / f"{name}.svg").read_text().lstrip().startswith("<?xml"), name
    tumble = hilstation("calibrate", str(cap), "--tumble", "--plot", str(tmp_path / "t"), cwd=tmp_path)
    assert tumble.returncode == 2 and "a --tumble run has none" in tumble.stderr
