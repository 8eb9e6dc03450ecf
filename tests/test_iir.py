"""filters/iir.py against scipy.signal, bit for bit: the simulated board, the filter chain and the tuner's
fallback run on it instead of scipy.signal (whose import is about a second a process), and a sample log made
again must be the same bytes (tests/test_sample_logs.py)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import given, settings
from hypothesis import strategies as st

from hilstation.filters import iir

# the DLPF of every profile (calibration/profiles/*.toml: ITG-3200 DLPF_CFG 0-6) at both internal rates, and
# any order the profile allows (1-8)
DLPF_HZ = (256.0, 188.0, 98.0, 42.0, 20.0, 10.0, 5.0)


@pytest.mark.parametrize("order", range(1, 9))
@pytest.mark.parametrize("fs_hz", [1000.0, 8000.0, 100.0])
def test_the_butterworth_designs_and_rest_states_are_scipys(order: int, fs_hz: float) -> None:
    rng = np.random.default_rng(order)
    for cutoff_hz in [*(f for f in DLPF_HZ if f < fs_hz / 2), *rng.uniform(0.01, 0.499, 30) * fs_hz]:
        b, a = ss.butter(order, cutoff_hz, btype="low", fs=fs_hz)
        mine_b, mine_a = iir.butter_lowpass(order, cutoff_hz, fs_hz)
        assert b.tobytes() == mine_b.tobytes() and a.tobytes() == mine_a.tobytes(), cutoff_hz
        assert ss.lfilter_zi(b, a).tobytes() == iir.lfilter_zi(b, a).tobytes(), cutoff_hz


def test_a_design_outside_its_range_is_refused() -> None:
    with pytest.raises(ValueError, match="cutoff"):
        iir.butter_lowpass(2, 500.0, 1000.0)
    with pytest.raises(ValueError, match="order"):
        iir.butter_lowpass(0, 10.0, 1000.0)


@settings(max_examples=300, deadline=None)
@given(
    order=st.integers(1, 8),
    n=st.integers(1, 400),
    columns=st.integers(0, 3),
    seed=st.integers(0, 2**32 - 1),
    scale=st.floats(1e-6, 1e6),
    design=st.booleans(),
)
def test_lfilter_is_scipys_to_the_last_bit(
    *, order: int, n: int, columns: int, seed: int, scale: float, design: bool
) -> None:
    """Any order, a 1-D signal (columns 0) or columns filtered down axis 0, from any state."""
    rng = np.random.default_rng(seed)
    if design:
        b, a = ss.butter(order, rng.uniform(0.01, 0.49) * 1000.0, fs=1000.0)
    else:  # any coefficients, a numerator shorter than the denominator and a[0] not 1 included
        b = rng.normal(size=int(rng.integers(1, order + 2)))
        a = np.r_[rng.uniform(0.5, 2.0), rng.normal(size=order) * 0.2]
    shape = (n,) if columns == 0 else (n, columns)
    x = rng.normal(size=shape) * scale
    zi = rng.normal(size=(max(len(a), len(b)) - 1, *shape[1:]))
    y, zf = ss.lfilter(b, a, x, axis=0, zi=zi)
    mine_y, mine_zf = iir.lfilter(b, a, x, zi)
    assert mine_y.shape == y.shape and mine_zf.shape == zf.shape
    # the same bits: a sign of zero or a last-place rounding would differ in a float32 frame's bytes
    assert mine_y.tobytes() == np.asarray(y).tobytes() and mine_zf.tobytes() == np.asarray(zf).tobytes()


@settings(max_examples=200, deadline=None)
@given(order=st.integers(1, 8), n=st.integers(1, 300), columns=st.integers(1, 3), seed=st.integers(0, 2**32 - 1))
def test_the_interpreted_and_the_compiled_recursion_are_both_scipys_to_the_last_bit(
    *, order: int, n: int, columns: int, seed: int
) -> None:
    """lfilter runs short blocks interpreted until numba is loaded, longer ones compiled: either gives the bits."""
    rng = np.random.default_rng(seed)
    b, a = ss.butter(order, rng.uniform(0.01, 0.49) * 1000.0, fs=1000.0)
    x = rng.normal(size=(n, columns))
    zi = rng.normal(size=(order, columns))
    y, zf = ss.lfilter(b, a, x, axis=0, zi=zi)
    want = np.asarray(y).tobytes(), np.asarray(zf).tobytes()
    bb, aa = np.asarray(b, dtype=np.float64), np.asarray(a, dtype=np.float64)
    for run in (iir._df2t_interpreted, iir._kernel()):
        mine_y, mine_zf = run(bb, aa, np.ascontiguousarray(x), np.ascontiguousarray(zi))
        assert (mine_y.tobytes(), mine_zf.tobytes()) == want, run


def test_a_short_process_filters_without_loading_numba() -> None:
    # a fresh interpreter: a minute of a max-speed board's blocks, then a long signal (which loads the kernel)
    script = (
        "import sys, numpy as np\n"
        "from hilstation.filters import iir\n"
        "x = np.ones((78, 3))\n"
        "for _ in range(77): iir.lfilter([0.5, 0.5], [1.0, -0.2], x, np.zeros((1, 3)))\n"
        "print('numba' in sys.modules)\n"
        "iir.lfilter([0.5, 0.5], [1.0, -0.2], np.ones((100_000, 3)), np.zeros((1, 3)))\n"
        "print('numba' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["False", "True"], out


def test_a_process_that_defers_the_load_filters_interpreted_past_the_budget_until_it_loads_the_kernel() -> None:
    # a board on a clock (sim/device.py): no call may stall on numba's import; kernel_due() at half the budget
    script = (
        "import sys, numpy as np\n"
        "from hilstation.filters import iir\n"
        "iir.defer_kernel_load()\n"
        "x = np.ones((1000, 3))\n"
        "due = []\n"
        "for i in range(2 * iir.INTERPRETED_BUDGET_STEPS // 3000):\n"
        "    y, _ = iir.lfilter([0.5, 0.5], [1.0, -0.2], x, np.zeros((1, 3)))\n"
        "    due.append(iir.kernel_due())\n"
        "first = due.index(True) + 1  # calls of 3,000 steps each\n"
        "print('numba' in sys.modules, round(first * 3000 / iir.INTERPRETED_BUDGET_STEPS, 2), all(due[first:]))\n"
        "iir.compile_kernel()\n"
        "z, _ = iir.lfilter([0.5, 0.5], [1.0, -0.2], x, np.zeros((1, 3)))\n"
        "print(iir.kernel_due(), z.tobytes() == y.tobytes())\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.split() == ["False", "0.5", "True", "False", "True"], out


@given(
    a=st.lists(st.floats(-2.0, 2.0, allow_nan=False), min_size=1, max_size=4).map(lambda r: [1.0, *r]),
    y=st.lists(st.floats(-1e6, 1e6, allow_nan=False), min_size=1, max_size=5),
)
def test_the_state_from_past_outputs_is_lfiltics(a: list[float], y: list[float]) -> None:
    past = y[: len(a) - 1]
    assert iir.lfiltic_outputs(a, past).tobytes() == np.asarray(ss.lfiltic([1.0], a, past)).tobytes()
