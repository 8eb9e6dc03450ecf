"""The live view's ring of samples: a read's run of samples (a SampleBlock) and the same samples one message at a
time give the same view, across the ring's wrap, with the loss counted the same."""

from __future__ import annotations

import numpy as np

from hilstation.bench.live import MAX_KEPT, LiveStream
from hilstation.protocol.sample_block import SAMPLE_ROW, SampleBlock
from hilstation.protocol.stream import block_received


def rows(first_seq: int, n: int, period_us: int = 1000) -> np.ndarray:
    r = np.zeros(n, dtype=SAMPLE_ROW)
    seq = np.arange(first_seq, first_seq + n)
    r["frame_seq"] = seq % 65536
    r["sample_seq"] = seq
    r["device_time_us"] = seq * period_us
    r["gyro_raw_lsb"] = np.stack([seq % 100, -(seq % 50), seq % 7], axis=1)
    r["accel_raw_lsb"] = np.stack([seq % 3, seq % 5, 256 + seq % 11], axis=1)
    r["param_generation"] = seq // 10_000
    r["pitch_deg"] = (seq % 360) / 10
    r["roll_deg"] = -(seq % 180) / 10
    return r


def test_blocks_and_single_samples_give_the_same_view_across_the_ring_wrap() -> None:
    rng = np.random.default_rng(3)
    by_block, by_message = LiveStream(), LiveStream()
    seq, total = 0, 0
    while total < 2 * MAX_KEPT + 777:
        n = int(rng.integers(1, 400))
        block = SampleBlock(rows(seq, n))
        seq += n + (5 if rng.random() < 0.05 else 0)  # now and then a gap of 5 lost samples
        total += n
        by_block.take([block])
        for item in block_received(block):
            by_message(item)
    a, b = by_block.view(), by_message.view()
    assert (a.samples, a.lost, a.gaps) == (b.samples, b.lost, b.gaps) and a.samples == total and a.lost > 0
    assert a.t_s[0] >= -10.0 and a.t_s.size > 9_900  # the last 10 s of device time at 1 kHz, a gap or so in it
    for name in ("t_s", "gyro_dps", "accel_g", "pitch_deg", "roll_deg"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.generation == b.generation == 4 and a.rate_hz == b.rate_hz
