"""`hilstation capture`: record a board's stream to an MCAP capture file.

  hilstation capture --port /dev/ttyACM0 --duration 1h --out run.mcap --label "bench A, 22 degC"
  hilstation capture --port "sim://?profile=paper&speed=max" --duration 1h --out paper.mcap

The duration is device time, so an accelerated simulated hour takes seconds. Ctrl-C ends the capture
early with a complete file. A USB unplug is survived: hilstation reconnects to the same board (by its USB
serial number where the OS gives one, else by path), records the outage and goes on in the same file.

exit codes: 0 complete; 130 stopped by Ctrl-C or SIGTERM (file complete); 2 bad arguments;
3 the port cannot be opened; 4 the board failed or did not come back within --reconnect-timeout
(file complete up to then), or claimed or streamed what it cannot mean (a sample_seq ahead of its clock:
the file holds the run up to it); 5 the file cannot be written (disk full: the file holds all but the last
second), or the path stopped naming it while recording (deleted with its folder: stopped at once; moved:
finished where it went, and named)
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from types import FrameType

from hilstation.bench.capture import CaptureEnd, CaptureRequest, capture
from hilstation.bench.progress import Cancel, Step
from hilstation.cli.outputs import require_file
from hilstation.durations import format_duration_s, parse_duration_s

EXIT_INTERRUPTED = 130
EXIT_DEVICE_LOST = 4


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--port", required=True, help="serial port, pty path, socket://HOST:PORT or sim://?OPTIONS")
    parser.add_argument("--duration", required=True, help="device time to record: 90s, 10m, 1h, 1h30m")
    parser.add_argument("--out", required=True, type=Path, help="capture file to write (.mcap)")
    parser.add_argument("--label", default="", help="a short name for this run, stored in the file")
    parser.add_argument("--notes", default="", help="free text stored in the file (setup, temperature, ...)")
    parser.add_argument("--raw", action="store_true", help="also store every received byte (forensics)")
    parser.add_argument("--force", action="store_true", help="replace --out if it exists")
    parser.add_argument("--reconnect-timeout", default="60s", help="how long to wait for an unplugged board [60s]")
    parser.add_argument("--quiet", action="store_true", help="no progress display")
    parser.add_argument(
        "--log-time",
        choices=["host", "device"],
        default="host",
        help="MCAP log_time: the host's receive time, or the device's clock from the first sample (a viewer's "
        "timeline then shows an accelerated hour as an hour) [host]",
    )
    parser.set_defaults(run=run)


class _ProgressLine:
    """One status line on a terminal, a line every 10% otherwise (logs stay readable)."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.tty = sys.stderr.isatty()
        self._last_decile = -1

    def __call__(self, step: Step) -> None:
        if self.quiet:
            return
        f = step.figures
        frac = step.fraction or 0.0
        state = "" if f["connected"] else "  [board disconnected, reconnecting]"
        text = (
            f"{format_duration_s(f['device_s'])} / {format_duration_s(f['duration_s'])} "
            f"(remaining {format_duration_s(f['remaining_s'])})  {f['rate_hz']:6.2f} Hz  "
            f"lost {f['lost']}  link errors {f['link_errors']}  outages {f['outages']}{state}"
        )
        if self.tty:
            bar = "#" * int(frac * 20)
            print(f"\r[{bar:<20}] {text}\x1b[K", end="", file=sys.stderr, flush=True)
        elif int(frac * 10) > self._last_decile or not f["connected"]:
            self._last_decile = int(frac * 10)
            print(f"capture: {100 * frac:3.0f}%  {text}", file=sys.stderr, flush=True)

    def done(self) -> None:
        if self.tty and not self.quiet:
            print(file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    duration = parse_duration_s(args.duration)
    reconnect = parse_duration_s(args.reconnect_timeout)
    out: Path = args.out
    require_file(out, "--out", "a capture is a file (indexed at the end, synced to disk every second)")
    cancel = Cancel()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        cancel.cancel()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    if hasattr(signal, "SIGXFSZ"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a file-size limit is an I/O error, not a kill
    progress = _ProgressLine(args.quiet)
    request = CaptureRequest(
        port=args.port,
        out=out,
        duration_s=duration,
        label=args.label,
        notes=args.notes,
        raw_frames=args.raw,
        overwrite=args.force,
        reconnect_timeout_s=reconnect,
        device_clock=args.log_time == "device",
    )
    try:
        result = capture(request, progress, cancel)
    finally:
        progress.done()
    outages = len(result.outages)
    print(
        f"{out}: {result.samples} samples, {format_duration_s(result.device_s)} of device time in "
        f"{format_duration_s(result.wall_s)}; {result.lost} lost in {result.gaps} gaps, "
        f"{result.link_errors} link errors, {outages} outage{'s' * (outages != 1)}; {result.reason}"
    )
    if result.out_of_cal:
        print(
            f"hilstation: warning: {result.out_of_cal} samples were outside the board's thermal calibration "
            f"(THERMAL_CLIPPED: compensated as at the nearer end of its range); `hilstation info {out}` says when",
            file=sys.stderr,
        )
    if result.reason is CaptureEnd.INTERRUPTED:
        return EXIT_INTERRUPTED
    ended_badly = {
        CaptureEnd.OUTAGE_PAST_END: (
            f"the board came back only after the run's end; the last {result.lost_at_end} samples of the run were "
            f"never received ({out} holds the run up to the outage)"
        ),
        CaptureEnd.DEVICE_LOST: (
            f"the board did not come back within {args.reconnect_timeout}; {out} holds the run up to the unplug"
        ),
        CaptureEnd.DEVICE_FAULT: f"{result.fault} ({out} holds the run up to it)",
    }
    if result.reason in ended_badly:
        print(f"hilstation: error: {ended_badly[result.reason]}", file=sys.stderr)
        return EXIT_DEVICE_LOST
    return 0
