"""The pure parts of push and verify: the plan against the schema, and the replay of a board's stream."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hilstation.filters import FilterParams, run_chain
from hilstation.filters.params import ThermalParams
from hilstation.protocol import (
    PARAM_SPECS,
    PARAMS_BY_NAME,
    SCHEMA_HASH,
    schema_hash,
    schema_lineage,
    staged_crc,
    to_bits,
)
from hilstation.protocol.messages import SampleFlag
from hilstation.push.plan import PlanError, commit_crc, expected_values, mismatches, plan_changes, target_bits
from hilstation.sim.profile import load_profile
from hilstation.sim.sensors import SensorSimulator
from hilstation.verify.replay import BoardStream, compare, stretches, warmup
from tests.helpers import EXAMPLE_THERMAL


def test_plan_sends_only_what_differs_bit_for_bit() -> None:
    b = PARAMS_BY_NAME["cf_b"]
    avg = PARAMS_BY_NAME["gyro_avg_len"]
    current = {s.id: s.default_bits for s in PARAMS_BY_NAME.values()}
    target = target_bits({"cf_b": 0.985, "gyro_avg_len": 7}, source="t")  # 0.985 is already there
    changes = plan_changes(current, target)
    assert [c.spec.name for c in changes] == ["gyro_avg_len"]
    assert changes[0].old == 5 and changes[0].new == 7
    # 0.9850001 is another f32 (one ulp is 6e-8 here): a real change; 0.98500001 rounds to the same bits
    assert plan_changes(current, target_bits({"cf_b": 0.9850001}, source="t"))
    assert not plan_changes(current, target_bits({"cf_b": 0.98500001}, source="t"))
    exp = expected_values(current, changes)
    assert exp[avg.id] == 7 and exp[b.id] == b.default_bits
    assert commit_crc(changes) == staged_crc({avg.id: (avg.type, 7)})
    assert mismatches(exp, {**exp, avg.id: 5}) == ("gyro_avg_len: expected 7 (0x00000007), read 5 (0x00000005)",)


def test_plan_refuses_nan_and_an_empty_record() -> None:
    with pytest.raises(PlanError, match="cf_b = nan is outside"):
        target_bits({"cf_b": float("nan")}, source="t")
    with pytest.raises(PlanError, match="holds no parameters"):
        target_bits({}, source="t")


def board_stream(
    params: FilterParams,
    n: int,
    start: int,
    board_params: FilterParams | None = None,
    temp_raw_lsb: np.ndarray | None = None,
) -> BoardStream:
    """A board that has been running since sample 0; the host sees it from `start` on."""
    block = SensorSimulator(load_profile("paper"), seed=3).next_block(n)
    temp = block.temp_raw_lsb if temp_raw_lsb is None else temp_raw_lsb
    out = run_chain(board_params or params, block.gyro_raw_lsb, block.accel_raw_lsb, temp)
    seq = np.arange(n, dtype=np.int64)
    return BoardStream(
        seq[start:],
        np.zeros(n - start, dtype=np.int64),
        block.gyro_raw_lsb[start:].astype(np.int64),
        block.accel_raw_lsb[start:].astype(np.int64),
        np.asarray(temp[start:], dtype=np.int64),
        out.pitch_deg[start:].astype(np.float64),
        out.roll_deg[start:].astype(np.float64),
    )


def test_replay_compares_the_thermally_compensated_chain() -> None:
    # a board compensating a cubic bias(T) while its die warms from 10 to 40 degC: the host's replay with the
    # board's thermal parameters matches it; one that leaves the compensation out does not
    n = 6000
    temp = np.rint(-13200 + (np.linspace(10.0, 40.0, n) - 35.0) * 280).astype(np.int64)
    thermal = EXAMPLE_THERMAL
    p = FilterParams(b=0.98, gyro_median_len=3, gyro_avg_len=5, thermal=thermal)
    stream = board_stream(p, n, 100, temp_raw_lsb=temp)
    same = compare(stream, p)
    assert same.compared > 5000 and max(same.max_pitch_err_deg, same.max_roll_err_deg) < 1e-3
    without = compare(stream, dataclasses.replace(p, thermal=ThermalParams()))
    assert max(without.max_pitch_err_deg, without.max_roll_err_deg) > 0.05


def test_replay_follows_a_board_joined_mid_run() -> None:
    p = FilterParams(b=0.99, gyro_median_len=3, gyro_avg_len=7, accel_median_len=5, accel_avg_len=9)
    r = compare(board_stream(p, 3000, 1234), p)
    assert warmup(p) == 12
    assert r.compared == 3000 - 1234 - 13 and r.stretches == 1
    assert r.max_err_deg < 1e-5


@pytest.mark.parametrize(
    "wrong",
    [
        FilterParams(b=0.98),  # another constant
        FilterParams(accel_avg_len=6),  # another window
        FilterParams(gyro_bias_dps=(0.0, 0.05, 0.0)),  # a bias the board does not subtract
    ],
)
def test_replay_catches_a_board_that_computes_something_else(wrong: FilterParams) -> None:
    r = compare(board_stream(FilterParams(), 3000, 500, board_params=wrong), FilterParams())
    assert r.compared > 2000
    assert not r.passed(1e-3)


def test_stretches_end_at_gaps_and_filter_resets() -> None:
    seq = np.array([5, 6, 7, 9, 10, 11, 12, 0xFFFFFFFF, 0, 1], dtype=np.int64)
    flags = np.zeros(10, dtype=np.int64)
    flags[5] = int(SampleFlag.FILTER_RESET)
    assert stretches(seq, flags) == [(0, 3), (3, 5), (5, 7), (7, 10)]  # u32 wrap 0xFFFFFFFF -> 0 is no gap


def test_a_lost_sample_does_not_count_as_a_difference() -> None:
    p = FilterParams()
    s = board_stream(p, 2000, 0)
    keep = np.ones(2000, dtype=bool)
    keep[[700, 701, 1500]] = False
    cut = BoardStream(*(getattr(s, f)[keep] for f in BoardStream.__dataclass_fields__))
    r = compare(cut, p)
    assert r.stretches == 3 and r.max_err_deg < 1e-5


def test_bits_helper_round_trips() -> None:
    assert to_bits(PARAMS_BY_NAME["cf_b"].type, 0.985) == 0x3F7C28F6


def test_a_record_of_a_schema_this_one_extends_still_pushes_and_no_other() -> None:
    # 0xA23D40C2: the 16 parameters before the thermal ones (ids 17-38) were added; ids 1..16 are unchanged
    assert schema_lineage.extends(0xA23D40C2) and schema_lineage.extends(SCHEMA_HASH)
    assert target_bits({"cf_b": 0.99}, source="old.json", record_schema_hash=0xA23D40C2)
    assert len(schema_lineage.ancestor_hashes()) == len(PARAM_SPECS)
    with pytest.raises(PlanError, match="does not extend it"):
        target_bits({"cf_b": 0.99}, source="t", record_schema_hash=0x12345678)
    # a schema whose parameter 1 differed (another range) is not an ancestor, even with the same ids
    changed = [dataclasses.replace(PARAM_SPECS[0], max_bits=to_bits(PARAM_SPECS[0].type, 0.5)), *PARAM_SPECS[1:16]]
    assert not schema_lineage.extends(schema_hash(changed))


def test_a_thermal_range_that_is_not_one_is_refused() -> None:
    good = {"thermal_t_min_c": 5.0, "thermal_t_ref_c": 25.0, "thermal_t_max_c": 45.0}
    assert len(target_bits(good, source="r.json")) == 3
    with pytest.raises(PlanError, match=r"thermal_t_min_c = 50\.0 is above thermal_t_max_c = 45\.0"):
        target_bits(good | {"thermal_t_min_c": 50.0}, source="r.json")
    with pytest.raises(PlanError, match=r"thermal_t_ref_c = 60\.0 lies outside"):
        target_bits(good | {"thermal_t_ref_c": 60.0}, source="r.json")
    with pytest.raises(PlanError, match=r"thermal_t_ref_c = 1\.0 lies outside"):
        target_bits(good | {"thermal_t_ref_c": 1.0}, source="r.json")
