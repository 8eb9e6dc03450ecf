"""`hilstation import` on the real recordings: their original files, rebuilt from sample_logs/ bit for bit."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from hilstation.log.reader import load_capture
from tests.conftest import hilstation
from tests.sample_logs import MPU_10MIN, XSENS, rebuild_sources


@pytest.fixture(scope="module")
def mpu_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The MPU-6050 data set's 10-minute CSV, exactly as published (its sha256 is checked in test_sample_logs)."""
    (path,) = rebuild_sources(MPU_10MIN, tmp_path_factory.mktemp("mpu6050"))
    return path


@pytest.fixture(scope="module")
def xsens_txt(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """IMU-TK's xsens_acc.txt and xsens_gyro.txt, exactly as published."""
    acc, gyro = rebuild_sources(XSENS, tmp_path_factory.mktemp("xsens"))
    return acc, gyro


def as_published(values: object, published: list[str]) -> bool:
    """True when each value, rounded to the significant digits of its published string, is that string."""
    ours = []
    for value, text in zip(np.asarray(values, dtype=float), published, strict=True):
        digits = len(text.lstrip("-0.").replace(".", ""))
        ours.append(f"{value:.{digits}g}")
    assert ours == published
    return True


def test_mpu6050_counts_and_published_figures(tmp_path: Path, mpu_csv: Path) -> None:
    out = tmp_path / "mpu.mcap"
    proc = hilstation("import", str(mpu_csv), "--preset", "mpu6050", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    c = load_capture(out)
    with mpu_csv.open() as f:
        table = list(csv.reader(f))[1:]
    rows = np.array([[int(x) if i else 0 for i, x in enumerate(r)] for r in table])
    t_host_s = np.array([float(r[0]) for r in table])
    assert c.samples.size == 65067
    assert np.array_equal(c.samples["gyro_raw_lsb"], rows[:, 1:4])  # every count, exactly
    assert np.array_equal(c.samples["accel_raw_lsb"], rows[:, 4:7])
    assert np.array_equal(c.samples["temp_raw_lsb"], rows[:, 7])
    assert abs(65067 / c.device_span_s - 99.3) < 0.05  # N/duration, not the bursty host times
    # the author's published full-record figures (README.txt; MATLAB's std normalises by N-1), digit for digit
    assert as_published(c.gyro_dps.mean(axis=0), ["4.53532", "0.0473246", "1.12211"])
    assert as_published(c.gyro_dps.std(axis=0, ddof=1), ["0.126355", "0.0912336", "0.112979"])
    assert as_published(c.accel_g.mean(axis=0), ["0.0407945", "0.0657738", "-1.03408"])
    assert as_published(c.accel_g.std(axis=0, ddof=1), ["0.00312796", "0.00311681", "0.00497871"])
    assert as_published([c.temp_degc.mean()], ["25.3068"])
    assert np.array_equal(c.host_time_ns, np.rint(t_host_s * 1e9))  # each row's own time, kept as log_time
    # the same as the committed conversion, sample for sample
    assert c.samples.tobytes() == load_capture(MPU_10MIN).samples.tobytes()
    source = c.meta("hilstation.source")
    assert source["preset"] == "mpu6050" and source["files"][0]["rows"] == 65067
    info = hilstation("info", str(out))
    assert "imported (csv, preset mpu6050)" in info.stdout and "sha256" in info.stdout


def test_xsens_pair(tmp_path: Path, xsens_txt: tuple[Path, Path]) -> None:
    out = tmp_path / "xsens.mcap"
    acc, gyro = xsens_txt
    proc = hilstation("import", str(acc), str(gyro), "--preset", "xsens-imutk", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    c = load_capture(out)
    assert c.samples.size == 51175
    first = np.loadtxt(acc, max_rows=1)
    assert tuple(c.samples["accel_raw_lsb"][0]) == tuple(int(v) - 32768 for v in first[1:])
    assert np.linalg.norm(c.accel_g[:5000].mean(axis=0)) == pytest.approx(1.0, abs=1e-3)
    assert c.meta("hilstation.source")["gyro_scale_known"] is False


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("a,b,c\n1,2,3\n4,5,6\n", "need columns gyro_x/y/z"),
        ("t,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n0,1.5,0,0,0,0,1\n1,0,0,0,0,0,1\n", "not integer counts"),
        ("t,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z\n0,x,0,0,0,0,1\n1,0,0,0,0,0,1\n", "not numeric"),
    ],
)
def test_bad_csv_is_a_one_line_error(tmp_path: Path, content: str, message: str) -> None:
    src = tmp_path / "bad.csv"
    src.write_text(content)
    proc = hilstation("import", str(src), "--preset", "mpu6050", "--out", str(tmp_path / "x.mcap"))
    assert proc.returncode == 2
    assert message in proc.stderr and proc.stderr.count("\n") == 1
    assert not (tmp_path / "x.mcap").exists()


def test_generic_csv_with_named_columns_and_a_scale_per_column(tmp_path: Path) -> None:
    src = tmp_path / "units.csv"
    rate = np.array([[0.5, -0.25, 0.0]] * 100)
    lines = ["time_s,wx_dps,wy_dps,wz_dps,fx_g,fy_g,fz_g"]
    lines += [f"{i / 50:.3f},{w[0]},{w[1]},{w[2]},0.0,0.015625,1.0" for i, w in enumerate(rate)]
    src.write_text("\n".join(lines) + "\n")
    out = tmp_path / "units.mcap"
    proc = hilstation(
        "import",
        str(src),
        "--preset",
        "generic",
        "--out",
        str(out),
        "--map",
        "gyro=wx_dps,wy_dps,wz_dps",
        "--map",
        "accel=fx_g,fy_g,fz_g",
        "--map",
        "time=time_s",
        "--scale",
        "wx_dps=16",
        "--scale",
        "wy_dps=16",
        "--scale",
        "wz_dps=16",
        "--scale",
        "fx_g=256",
        "--scale",
        "fy_g=256",
        "--scale",
        "fz_g=256",
        "--gyro-lsb-per-dps",
        "16",
        "--accel-lsb-per-g",
        "256",
    )
    assert proc.returncode == 0, proc.stderr
    c = load_capture(out)
    assert tuple(c.samples["gyro_raw_lsb"][0]) == (8, -4, 0) and tuple(c.samples["accel_raw_lsb"][0]) == (0, 4, 256)
    np.testing.assert_allclose(c.gyro_dps[0], [0.5, -0.25, 0.0])
    assert c.sample_period_s == pytest.approx(0.02)
    assert c.meta("hilstation.source")["counts_per_unit"]["wx_dps"] == 16
