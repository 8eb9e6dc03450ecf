"""The thermal fit as firmware parameters, a constant moved to T_ref, and the compensation's check (pure), and
the calibrate workflow that uses them: a later calibration on a board with compensation on keeps the curve and
moves its level."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hilstation.calib.thermal_check import check, directions
from hilstation.calib.thermal_params import at_ref
from hilstation.filters.board import params_from_values
from hilstation.filters.params import ThermalParams
from hilstation.filters.thermal import thermal_offsets
from hilstation.log.reader import load_capture
from hilstation.protocol import SCHEMA_HASH
from tests.conftest import ROOT, hilstation
from tests.helpers import EXAMPLE_THERMAL

CURVE = EXAMPLE_THERMAL


def test_a_constant_measured_warm_is_moved_to_t_ref_along_the_curve() -> None:
    temps = np.full(1000, 35.0)
    measured = {"gyro_bias_x_dps": 1.0, "gyro_bias_z_dps": -0.5, "accel_offset_z_g": 0.06, "cf_b": 0.98}
    moved, done = at_ref(measured, CURVE, temps)
    d = 10.0
    assert done
    assert moved["gyro_bias_x_dps"] == pytest.approx(1.0 - (0.03 * d - 4e-4 * d**2 + 1.2e-5 * d**3))
    assert moved["gyro_bias_z_dps"] == pytest.approx(-0.5 - (0.045 * d + 6e-4 * d**2 - 2e-5 * d**3))
    assert moved["accel_offset_z_g"] == pytest.approx(0.06 - (4.5e-3 * d - 4e-5 * d**2))
    assert moved["cf_b"] == 0.98 and "gyro_bias_y_dps" not in moved  # what it was not given, it leaves
    # beyond the range the board compensates as at its end: so is the constant moved
    hot, _ = at_ref({"gyro_bias_x_dps": 1.0}, CURVE, np.full(10, 60.0))
    edge, _ = at_ref({"gyro_bias_x_dps": 1.0}, CURVE, np.full(10, 45.0))
    assert hot == edge
    same, done = at_ref(measured, ThermalParams(), temps)  # compensation off: nothing moves
    assert same == measured and not done


def test_a_stationary_calibration_on_a_compensating_board_moves_its_bias_to_t_ref(tmp_path: Path) -> None:
    capture = ROOT / "sample_logs" / "paper-10min.mcap"
    names = ("gyro_tc1_x_dps_per_c", "gyro_tc1_y_dps_per_c", "gyro_tc1_z_dps_per_c", "accel_tc1_z_g_per_c")
    thermal = {"thermal_enable": 1, "thermal_t_ref_c": 20.0, "thermal_t_min_c": 0.0, "thermal_t_max_c": 40.0}
    thermal |= dict(zip(names, (0.1, -0.05, 0.02, 0.004), strict=True))
    record = tmp_path / "r.json"
    record.write_text(
        json.dumps(
            {
                "format": "hilstation.calibration",
                "version": 1,
                "parameter_schema_hash": f"0x{SCHEMA_HASH:08X}",
                "parameters": thermal,
            }
        )
    )
    plain = tmp_path / "plain.json"
    assert hilstation("calibrate", str(capture), "--out", str(plain)).returncode == 0
    proc = hilstation("calibrate", str(capture), "--out", str(record), "--kalibr", str(tmp_path / "imu.yaml"))
    assert proc.returncode == 0, proc.stderr
    assert "# Kalibr has no temperature model" in (tmp_path / "imu.yaml").read_text()  # said where it is lost
    got = json.loads(record.read_text())["parameters"]
    base = json.loads(plain.read_text())["parameters"]
    assert got["thermal_enable"] == 1 and got["gyro_tc1_x_dps_per_c"] == 0.1  # the curve stays
    # the level moves by the mean of what the board subtracts at the capture's temperatures (about 25 degC)
    temps = load_capture(capture).temp_degc
    params = params_from_values(got, ts_s=0.01, gyro_lsb_per_dps=1.0, accel_lsb_per_g=1.0)
    gyro, accel, _ = thermal_offsets(params.thermal, temps)
    for i, a in enumerate("xyz"):
        assert got[f"gyro_bias_{a}_dps"] == pytest.approx(base[f"gyro_bias_{a}_dps"] - gyro[:, i].mean(), abs=1e-9)
        assert got[f"accel_offset_{a}_g"] == pytest.approx(base[f"accel_offset_{a}_g"] - accel[:, i].mean(), abs=1e-9)
    assert abs(gyro[:, 0].mean()) > 0.4  # about 5 degC above T_ref at 0.1 deg/s/degC: the move is not nothing


def _ramp(n: int, ts_s: float, lo: float, hi: float) -> np.ndarray:
    half = n // 2
    return np.concatenate([np.linspace(lo, hi, half), np.linspace(hi, lo, n - half)])


def test_the_directions_follow_the_ramp_and_a_hold_keeps_the_last() -> None:
    ts = 0.1
    temp = np.concatenate([np.linspace(5, 45, 12000), np.full(3000, 45.0), np.linspace(45, 5, 12000)])
    temp += 0.05 * np.random.default_rng(1).standard_normal(temp.size)  # the reading's noise does not flip it
    heating = directions(temp, ts)
    assert heating[600:11400].all() and heating[12000:14300].all()  # the hold after heating: heating
    assert not heating[15600:26400].any()


def test_the_check_measures_what_the_compensation_leaves() -> None:
    ts = 0.1
    n = 60_000
    rng = np.random.default_rng(2)
    temp = _ramp(n, ts, 5.0, 45.0)
    heating = directions(temp, ts)
    d = temp - 25.0
    curve = 0.03 * d - 4e-4 * d**2 + 1.2e-5 * d**3  # about 1.5 deg/s peak to peak over 5..45
    hysteresis = np.where(heating, 0.02, -0.02)
    raw = np.column_stack([curve + hysteresis, 2 * curve, -curve]) + 0.05 * rng.standard_normal((n, 3))
    left = np.column_stack([hysteresis, hysteresis, hysteresis]) + 0.05 * rng.standard_normal((n, 3))
    ck = check(temp, raw, left, raw / 100, left / 100, t_min_degc=5.0, t_max_degc=45.0, ts_s=ts)
    assert ck.directions == ("heating", "cooling") and ck.bins >= 78
    centres = np.arange(5.5, 45.0, 1.0) - 25.0  # the bins' means lie on the curve at their centres
    at_centres = 0.03 * centres - 4e-4 * centres**2 + 1.2e-5 * centres**3
    p2p = float(at_centres.max() - at_centres.min())
    for a, scale in zip(ck.gyro, (1, 2, 1), strict=True):
        assert a.raw_p2p == pytest.approx(scale * p2p, rel=0.04)
        assert 0.035 < a.compensated_p2p < 0.06  # the hysteresis (0.04) and the bins' noise
        assert a.fraction == pytest.approx(a.compensated_p2p / a.raw_p2p)
    with pytest.raises(ValueError, match="does not reach the calibrated range"):
        check(temp, raw, left, raw, left, t_min_degc=60.0, t_max_degc=70.0, ts_s=ts)
    # the still mask decides: a moving stretch is not binned
    still = np.ones(n, dtype=bool)
    still[:30_000] = False
    half = check(temp, raw, left, raw, left, t_min_degc=5.0, t_max_degc=45.0, ts_s=ts, still=still)
    assert half.directions == ("cooling",) and half.samples <= 30_000
