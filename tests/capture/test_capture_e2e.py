"""The real `hilstation capture` process against `hilstation sim` over a real pty."""

from __future__ import annotations

import contextlib
import json
import os
import re
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hilstation.log.capture_events import CaptureEvent, StreamRestarted
from hilstation.log.reader import CaptureFormatError, load_capture
from tests.conftest import SUMMARY, poll_until
from tests.sim_process import StartSim

pytestmark = pytest.mark.slow  # the real capture process against the simulated board over a pty


HILSTATION = [sys.executable, "-m", "hilstation"]


def capture(*args: str, timeout: float = 300, **kw: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [*HILSTATION, "capture", *args], capture_output=True, text=True, timeout=timeout, check=False, **kw
    )  # type: ignore[call-overload]


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


@pytest.mark.slow
def test_one_accelerated_hour_with_zero_loss_and_flat_memory(tmp_path: Path, sims: StartSim) -> None:
    sim = sims("--speed", "max")
    out = tmp_path / "hour.mcap"
    start = time.monotonic()
    proc = subprocess.Popen(
        [*HILSTATION, "capture", "--port", str(sim.link), "--duration", "1h", "--out", str(out), "--label", "e2e hour"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    rss: list[int] = []
    while proc.poll() is None:
        time.sleep(0.5)
        if proc.poll() is None:
            rss.append(rss_kib(proc.pid))
    stdout, stderr = proc.communicate()
    wall = time.monotonic() - start
    assert proc.returncode == 0, stderr
    assert "360000 samples, 1:00:00 of device time" in stdout and "0 lost in 0 gaps" in stdout
    c = load_capture(out)
    assert c.truncated is None
    assert c.samples.size == 360_000
    seq = c.samples["sample_seq"].astype(np.int64)
    assert np.array_equal(np.diff(seq), np.ones(seq.size - 1, dtype=np.int64))
    assert c.lost_samples == 0
    assert c.meta("hilstation.summary")["reason"] == "complete"
    assert c.meta("hilstation.capture")["label"] == "e2e hour"
    # nothing accumulates per sample: what grows with the samples captured shows between the second quarter of the
    # run and the last one (medians; 10 MiB between them is 55 bytes a sample, a tighter bound than the 20 MiB over
    # the last three quarters it replaces). A moment's backlog is not that: at max speed the board sends as fast as the
    # capture reads, and where its writer waits on a busy machine the queue holds what came meanwhile (losing
    # nothing) and the writer takes it back; a writer that fell behind for good shows in the last quarter.
    quarter = len(rss) // 4
    second, last = rss[quarter : 2 * quarter], rss[3 * quarter :]
    growth_mib = (float(np.median(last)) - float(np.median(second))) / 1024
    assert second and growth_mib < 10, f"RSS KiB every 0.5 s: {' '.join(map(str, rss))}"
    steady = rss[quarter:]
    SUMMARY.append(
        f"capture e2e: one hour (360,000 samples) over a pty in {wall:.1f} s, 0 lost, "
        f"RSS {min(steady) / 1024:.0f}-{max(steady) / 1024:.0f} MiB over the last 3/4 of the run, "
        f"file {out.stat().st_size / 1e6:.1f} MB"
    )


def test_corruption_and_disconnect_loss_equals_what_the_simulator_dropped(tmp_path: Path, sims: StartSim) -> None:
    sim = sims("--speed", "max", "--corrupt", "5e-5", "--disconnect", "120:4")
    out = tmp_path / "noisy.mcap"
    proc = capture("--port", str(sim.link), "--duration", "5m", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    m = re.search(r"(\d+) samples, .*; (\d+) lost in (\d+) gaps, (\d+) link errors, (\d+) outage", proc.stdout)
    assert m, proc.stdout
    reported_lost, outages = int(m.group(2)), int(m.group(5))
    sim.stop()
    truth = sim.stats()["link"]
    c = load_capture(out)
    seq = c.samples["sample_seq"].astype(np.int64)
    first, last = int(seq[0]), int(seq[-1])
    delivered = sum(max(0, min(b, last) - max(a, first) + 1) for a, b in truth["delivered_runs"])
    sim_dropped = (last - first + 1) - delivered
    assert outages == 1
    assert int(m.group(4)) > 0  # corruption was seen
    assert reported_lost == sim_dropped == c.lost_samples
    assert reported_lost > 300  # the 4 s outage alone is 400 samples
    assert any(e.kind == "outage_end" for e in c.events)
    SUMMARY.append(f"capture e2e: corruption + 4 s unplug: reported loss {reported_lost} = simulator's {sim_dropped}")


def samples_on_disk(path: Path) -> int:
    """Samples a running capture has flushed so far (0 before its first chunk)."""
    return int(load_capture(path).samples.size) if path.exists() and path.stat().st_size > 0 else 0


def chunk_spans_s(path: Path) -> list[float]:
    """Host-time span of each complete chunk: what a kill at the worst moment could lose is one open chunk."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    chunks: list[Chunk] = []
    # the file ends mid-record (it was killed): the chunks before that are what counts
    with path.open("rb") as f, contextlib.suppress(Exception):
        chunks.extend(r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk))
    return [(c.message_end_time - c.message_start_time) / 1e9 for c in chunks if c.message_end_time]


@pytest.mark.slow
def test_sigkill_loses_at_most_about_a_second(tmp_path: Path, sims: StartSim) -> None:
    sim = sims()  # real time: device time runs with the wall clock
    out = tmp_path / "killed.mcap"
    proc = subprocess.Popen(
        [*HILSTATION, "capture", "--port", str(sim.link), "--duration", "1h", "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    on_disk = poll_until(lambda: (n := samples_on_disk(out)) >= 400 and n, 120, "4 s of samples flushed to disk")
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    c = load_capture(out)
    assert c.truncated is not None and "did not finish" in c.truncated
    assert c.samples.size >= on_disk  # everything flushed before the kill is still there
    spans = chunk_spans_s(out)
    assert len(spans) >= 3 and max(spans) <= 1.5, spans  # flushed every second: a kill loses at most that
    info = subprocess.run([*HILSTATION, "info", str(out)], capture_output=True, text=True, check=False)
    assert info.returncode == 0 and "NOTE: the file ends" in info.stdout
    SUMMARY.append(
        f"capture e2e: SIGKILL once {on_disk / 100:.1f} s were on disk kept {c.device_span_s:.2f} s; "
        f"the longest chunk held {max(spans):.2f} s of samples (what a kill loses at most)"
    )


def test_ctrl_c_ends_with_a_complete_file(tmp_path: Path, sims: StartSim) -> None:
    sim = sims("--speed", "5")
    out = tmp_path / "interrupted.mcap"
    proc = subprocess.Popen(
        [*HILSTATION, "capture", "--port", str(sim.link), "--duration", "1h", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    poll_until(lambda: samples_on_disk(out) > 200, 120, "the capture to be recording")
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stdout and "Traceback" not in stderr
    c = load_capture(out)
    assert c.truncated is None
    assert c.samples.size > 200
    assert c.meta("hilstation.summary")["reason"] == "interrupted"


def _limit_file_size() -> None:
    resource.setrlimit(resource.RLIMIT_FSIZE, (300_000, 300_000))


def test_full_disk_gives_a_clear_error_and_a_readable_file(tmp_path: Path, sims: StartSim) -> None:
    sim = sims("--speed", "max")
    out = tmp_path / "full.mcap"
    proc = capture(
        "--port", str(sim.link), "--duration", "1h", "--out", str(out), "--quiet", preexec_fn=_limit_file_size
    )
    assert proc.returncode == 5, proc.stderr
    assert proc.stderr.startswith(f"hilstation: error: writing {out} failed (File too large) after ")
    assert proc.stderr.count("\n") == 1
    c = load_capture(out)
    assert c.samples.size > 1000
    assert c.truncated is not None


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--out", "/nonexistent/dir/x.mcap"], "the directory /nonexistent/dir does not exist"),
        (["--duration", "soon"], "not a duration: 'soon'"),
    ],
)
def test_bad_arguments_are_one_line_errors(tmp_path: Path, args: list[str], message: str) -> None:
    base = {"--port": "sim://?speed=max&flash=none", "--duration": "1s", "--out": str(tmp_path / "x.mcap")}
    base.update(dict(zip(args[::2], args[1::2], strict=True)))
    proc = capture(*[x for kv in base.items() for x in kv])
    assert proc.returncode == 2
    assert message in proc.stderr and proc.stderr.count("\n") == 1


def test_existing_file_is_not_overwritten(tmp_path: Path) -> None:
    out = tmp_path / "keep.mcap"
    out.write_bytes(b"precious")
    proc = capture("--port", "sim://?speed=max&flash=none", "--duration", "2s", "--out", str(out))
    assert proc.returncode == 2 and "exists" in proc.stderr
    assert out.read_bytes() == b"precious"
    proc = capture("--port", "sim://?speed=max&flash=none", "--duration", "2s", "--out", str(out), "--force")
    assert proc.returncode == 0, proc.stderr
    assert load_capture(out).samples.size == 200


def test_missing_port_exit_code(tmp_path: Path) -> None:
    proc = capture("--port", "/dev/ttyNOPE9", "--duration", "2s", "--out", str(tmp_path / "x.mcap"))
    assert proc.returncode == 3
    assert not (tmp_path / "x.mcap").exists()  # nothing half-made left behind


def test_info_json_and_refusals(tmp_path: Path) -> None:
    out = tmp_path / "short.mcap"
    assert capture("--port", "sim://?speed=max&flash=none", "--duration", "30s", "--out", str(out)).returncode == 0
    info = subprocess.run([*HILSTATION, "info", str(out), "--json"], capture_output=True, text=True, check=False)
    report = json.loads(info.stdout)
    assert report["samples"] == 3000 and report["lost_samples"] == 0
    assert abs(report["duration_s"] - 30.0) < 1e-6 and abs(report["rate_hz"] - 100.0) < 1e-6
    assert report["parameters"]["cf_b"] == pytest.approx(0.985, abs=1e-6)
    assert report["channels"]["/imu/sample"] == 3000
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    bad = subprocess.run([*HILSTATION, "info", str(junk)], capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and "is not an MCAP file" in bad.stderr and bad.stderr.count("\n") == 1
    assert os.path.getsize(junk) == 23


def test_raw_frames_channel_holds_every_byte(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    from hilstation.protocol import MessageDecoder, Received
    from hilstation.protocol.messages import Sample

    out = tmp_path / "raw.mcap"
    proc = capture(
        "--port", "sim://?speed=max&flash=none&corrupt=1e-4", "--duration", "20s", "--out", str(out), "--raw"
    )
    assert proc.returncode == 0, proc.stderr
    with out.open("rb") as f:
        raw = b"".join(m.data for _, _, m in make_reader(f).iter_messages(topics=["/raw/frames"]))
    seqs = [
        i.message.sample_seq
        for i in MessageDecoder().feed(raw)
        if isinstance(i, Received) and isinstance(i.message, Sample)
    ]
    stored = load_capture(out).samples["sample_seq"].tolist()
    assert stored == [s for s in seqs if stored[0] <= s <= stored[-1]]  # the forensic copy explains the file


def test_every_json_message_carries_its_host_time(tmp_path: Path) -> None:
    """docs/log-format.md: every status, event and log message has host_time_ns, equal to its log_time."""
    from mcap.reader import make_reader

    out = tmp_path / "events.mcap"
    port = "sim://?speed=max&flash=none&corrupt=2e-4&disconnect=8:2"
    proc = capture("--port", port, "--duration", "20s", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    kinds: dict[str, set[str]] = {}
    with out.open("rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            if channel.message_encoding != "json":
                continue
            record = json.loads(message.data)
            assert record["host_time_ns"] == message.log_time, (channel.topic, record)
            kinds.setdefault(channel.topic, set()).add(record.get("kind", ""))
    assert {"/device/status", "/capture/event"} <= set(kinds)
    assert {"capture_start", "gap", "outage_start", "outage_end", "capture_stop"} <= kinds["/capture/event"]


@pytest.mark.slow
def test_a_board_that_resets_mid_capture_is_handshaken_again_and_the_capture_completes(
    tmp_path: Path, sims: StartSim
) -> None:
    """The MCU resets (watchdog, brown-out) while USB stays up: no outage, just a silent stream that wants HELLO."""
    # accelerated real time over a pty; the reset 6 s of device time into the capture's stream, however long the
    # capture took to start (a reset at 6 s from power-on came before the stream on a busy machine)
    sim = sims("--speed", "4", "--reset-on", "STREAM_START:1:6")
    out = tmp_path / "reset.mcap"
    proc = capture("--port", str(sim.link), "--duration", "20s", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.rstrip().endswith("complete")
    c = load_capture(out)
    assert c.samples.size == 2000  # 20 s of device time, the restart's pause not counted as time
    kinds = [e.kind for e in c.events]
    assert kinds.count("device_restart") == 1 and kinds.count("stream_restarted") == 1
    assert "outage_start" not in kinds
    restart = next(e for e in c.events if isinstance(e, StreamRestarted))
    assert "reset" in restart.reason
    assert c.meta("hilstation.summary")["restarts"] == 1
    # the new boot's counter (already past the old one at speed 4) is no loss, its clock no device time
    assert c.lost_samples == 0 and c.meta("hilstation.summary")["lost"] == 0
    assert abs(c.device_span_s - 19.99) < 0.011
    assert c.meta("hilstation.summary")["device_s"] == 20.0  # counted in whole microseconds: exact


@pytest.mark.parametrize("reset_s", ["3.005", "7", "12.3456"])
def test_the_run_length_across_a_reset_is_exact(tmp_path: Path, reset_s: str) -> None:
    out = tmp_path / "reset.mcap"
    port = f"sim://?speed=max&flash=none&reset={reset_s}"
    proc = capture("--port", port, "--duration", "20s", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    c = load_capture(out)
    summary = c.meta("hilstation.summary")
    assert (c.samples.size, summary["device_s"], summary["restarts"], c.lost_samples) == (2000, 20.0, 1, 0)


def _events(path: Path) -> list[CaptureEvent]:
    try:
        return load_capture(path).events
    except (CaptureFormatError, OSError):
        return []  # not written far enough yet


def _samples_on_disk(path: Path) -> int:
    try:
        return int(load_capture(path).samples.size)
    except (CaptureFormatError, OSError):
        return 0  # not written far enough yet


def test_sigterm_while_reconnecting_ends_the_capture_at_once(tmp_path: Path, sims: StartSim) -> None:
    # it used to be held until --reconnect-timeout, then exit 4 (issue 14); the timeout here is 10 minutes,
    # so a capture that waited it out would fail communicate()'s bound
    # the board goes once the capture has samples on disk (a board process killed: its pty closes, as a pulled
    # cable's does, and never comes back), not at a device time a slow start-up of the capture may miss
    sim = sims("--speed", "5")
    out = tmp_path / "away.mcap"
    args = ["capture", "--port", str(sim.link), "--duration", "1h", "--reconnect-timeout", "10m", "--out", str(out)]
    proc = subprocess.Popen(
        [*HILSTATION, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    poll_until(lambda: _samples_on_disk(out), 120, "the capture's first samples on disk")
    sim.proc.kill()
    poll_until(lambda: any(e.kind == "outage_start" for e in _events(out)) or None, 120, "the board to vanish")
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert stdout.rstrip().endswith("; interrupted") and "Traceback" not in stderr
    summary = load_capture(out).meta("hilstation.summary")
    assert summary["reason"] == "interrupted" and summary["outages"][-1]["end_ns"] is None


def test_an_outage_past_the_end_counts_the_tail_lost_and_says_so(tmp_path: Path) -> None:
    # 60 s recorded, then the board away for 1000 s of a 5 min run: it said "0 lost, complete" (issue 14)
    out = tmp_path / "past.mcap"
    port = "sim://?speed=max&seed=5&disconnect=60:1000"
    proc = capture("--port", port, "--duration", "5m", "--out", str(out), "--quiet")
    assert proc.returncode == 4, proc.stderr
    m = re.search(r"(\d+) samples, .*; (\d+) lost in (\d+) gaps, .*; outage past the end$", proc.stdout.strip())
    assert m, proc.stdout
    samples, lost = int(m.group(1)), int(m.group(2))
    assert samples + lost == 30_000 and samples < 6100  # every sample of [0, 300) s is received or counted lost
    assert proc.stderr.count("\n") == 1 and f"the last {lost} samples of the run were never received" in proc.stderr
    summary = load_capture(out).meta("hilstation.summary")
    assert summary["reason"] == "outage past the end" and summary["lost_at_end"] == lost == summary["lost"]
    info = subprocess.run(
        [*HILSTATION, "info", str(out)], capture_output=True, text=True, check=True, timeout=120
    ).stdout
    assert f"and {lost} at the end of the run, never received" in info and "ended: outage past the end" in info


@pytest.mark.parametrize("limit_bytes", [0, 3000])
def test_a_disk_full_from_the_start_leaves_no_empty_file_and_says_so(
    tmp_path: Path, sims: StartSim, limit_bytes: int
) -> None:
    # it left a 0-byte file and said `hilstation info` reads it (issue 14)
    sim = sims("--speed", "max")
    out = tmp_path / "full.mcap"

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    proc = capture("--port", str(sim.link), "--duration", "1h", "--out", str(out), "--quiet", preexec_fn=limit)
    assert proc.returncode == 5, proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert "before any sample was on disk; the file holds no samples and is removed" in proc.stderr
    assert not out.exists()
