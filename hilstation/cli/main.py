"""The `hilstation` command: parses arguments, dispatches to a subcommand, turns errors into exit codes.

A HilstationError prints one line on stderr ("hilstation: error: ...") and exits with its exit code;
--debug shows the traceback instead. Ctrl-C exits 130 with one line, at any moment once Python runs this
module: while a subcommand's libraries are still loading too.

Start-up is kept short: only the chosen subcommand's module is imported (`hilstation --help` and
`--version` load no numerical library at all), so this module imports nothing heavy at its top.
"""

from __future__ import annotations

import _thread
import contextlib
import os
import signal
import sys
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, NoReturn

if TYPE_CHECKING:
    import argparse

EXIT_INTERRUPTED = 130

# name -> (module in hilstation.cli, one-line help); the order is the order of `hilstation --help`
COMMANDS: dict[str, tuple[str, str]] = {
    "capture": ("capture_cmd", "record a board's stream to an MCAP file"),
    "info": ("info_cmd", "summarise a capture file"),
    "calibrate": ("calibrate_cmd", "estimate bias, noise, Allan terms and offsets from a capture"),
    "thermal-check": ("thermal_check_cmd", "what the board's thermal compensation leaves on a warm-up it never saw"),
    "tune": ("tune_cmd", "grid search of b and the pre-filter windows"),
    "push": ("push_cmd", "push a calibration record's parameters to the board (verified, optionally saved)"),
    "verify": ("verify_cmd", "check that the board's filtered pitch/roll equal the host chain on its raw samples"),
    "export": ("export_cmd", "write a record's parameters as a C header, JSON or TOML"),
    "import": ("import_cmd", "convert another tool's log into a capture"),
    "convert": ("convert_cmd", "write a capture as a ROS 2 or ROS 1 bag, CSV or Parquet"),
    "view": ("view_cmd", "browse a whole capture in a window: traces, events, the Allan deviation of a span"),
    "scope": ("scope_cmd", "a live window on a board's stream: gyro, accelerometer, pitch/roll (needs a display)"),
    "boards": ("boards_cmd", "every board in the history: last calibrated, last pushed, flags"),
    "history": ("history_cmd", "a board's timeline from the history (bias, noise, offsets), or --rebuild DIR"),
    "report": ("report_cmd", "one HTML page of a board: device, capture, figures, calibration, tuning, pushes"),
    "probe": ("probe_cmd", "connect to a board, show what it is and a short look at its data"),
    "sim": ("sim_cmd", "run a simulated board on a pty or TCP port"),
    "flash": ("flash_cmd", "copy the LPC1768 image onto the mbed's USB drive, wait for the board, probe it"),
    "emu": ("emu_cmd", "run the LPC1768 image on an emulated mbed, its UART on a pty"),
    "sensor-feed": ("feed_cmd", "write raw sensor records for the C firmware's host build"),
    "protocol": ("protocol_cmd", "show the wire protocol or decode captured bytes"),
    "tui": ("tui_cmd", "the terminal UI: the board, its live stream, its parameters"),
}


def chosen_command(argv: Sequence[str]) -> str | None:
    """The subcommand named on the command line: the first word that is not an option (the top-level
    options take no values), or None."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def build_parser(argv: Sequence[str] = ()) -> argparse.ArgumentParser:
    """The argument parser, with the full parser of the chosen subcommand only (the others are listed)."""
    import argparse  # noqa: PLC0415 - after the interrupt guard is in place
    import importlib  # noqa: PLC0415

    from hilstation import __version__  # noqa: PLC0415

    parser = argparse.ArgumentParser(
        prog="hilstation", description="Bench workstation for low-cost MEMS inertial sensors."
    )
    parser.add_argument("--version", action="version", version=f"hilstation {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks for errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    chosen = chosen_command(argv)
    for name, (module_name, help_text) in COMMANDS.items():
        if name != chosen:
            sub.add_parser(name, help=help_text)  # listed in --help; its options load only when it is chosen
            continue
        module = importlib.import_module(f"hilstation.cli.{module_name}")
        command = sub.add_parser(
            name, help=help_text, description=module.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
        )
        module.add_arguments(command)
    return parser


def _run(argv: list[str]) -> int:
    from hilstation.errors import HilstationError  # noqa: PLC0415

    args = build_parser(argv).parse_args(argv)
    try:
        result: int = args.run(args)
    except HilstationError as exc:
        if args.debug:
            raise
        print(f"hilstation: error: {exc}", file=sys.stderr)
        return exc.exit_code
    return result


_SIGINT = {"seen": False}


def _on_sigint(signum: int, frame: object) -> None:
    """Python's own Ctrl-C handling, remembering that it happened: a KeyboardInterrupt raised while a compiled
    extension loads can come out as another exception (numpy turns it into an ImportError)."""
    _SIGINT["seen"] = True
    raise KeyboardInterrupt


def _unraisable(hook: Callable[[Any], object]) -> Callable[[Any], object]:
    """sys.unraisablehook that delivers a Ctrl-C again instead of printing it: a KeyboardInterrupt raised where
    Python cannot raise (a callback of the import system's module locks, a __del__) is reported as "Exception
    ignored", with a traceback, and the program went on to exit 0. Raised again, the signal comes back at the
    next point where it can stop the program."""

    def on_unraisable(unraisable: Any) -> object:
        if isinstance(unraisable.exc_value, KeyboardInterrupt) and _SIGINT["seen"]:
            # sent from another thread (one that does not wait to be started: the wait would take the signal):
            # raised here it would come out inside this hook, where it is ignored again
            _thread.start_new_thread(os.kill, (os.getpid(), signal.SIGINT))
            return None
        return hook(unraisable)

    return on_unraisable


# OpenBLAS (numpy's and scipy's, one pool each) starts a thread per core at import, and its idle threads spin:
# hilstation's linear algebra is a few small matrices, while its processes run side by side (the tuner's pool, a
# board's sim beside a capture, several boards at once), so more threads only take cores from each other. One
# thread: numpy's import 0.22 -> 0.08 s of CPU, the calibration and tuning tests 12-25% less CPU on 2 cores.
# Set before the subcommand imports numpy; a user's own setting wins.
BLAS_THREADS_ENV = {"OPENBLAS_NUM_THREADS": "1"}


def main(argv: Sequence[str] | None = None) -> int:
    for name, value in BLAS_THREADS_ENV.items():
        os.environ.setdefault(name, value)
    args = list(sys.argv[1:] if argv is None else argv)
    command = chosen_command(args)
    debug = "--debug" in (args[: args.index(command)] if command else args)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not when started with SIGINT ignored
        signal.signal(signal.SIGINT, _on_sigint)
        sys.unraisablehook = _unraisable(sys.unraisablehook)
    try:
        code = _run(args)
        sys.stdout.flush()
    except KeyboardInterrupt:
        if debug:
            raise
        _interrupted()
    except BrokenPipeError:
        # `hilstation ... | head`: the reader left, nothing to report; what is still buffered goes nowhere
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    except Exception:
        if debug or not _SIGINT["seen"]:
            raise
        _interrupted()  # whatever the interrupt became on its way out
    # The work is done and reported: a Ctrl-C while the interpreter shuts down must not print a traceback.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    return code


def _interrupted() -> NoReturn:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # one line, however many times Ctrl-C is pressed now
    print("hilstation: interrupted", file=sys.stderr)
    # Python 3.11 marks a KeyboardInterrupt raised inside exec() of a string (dataclasses and namedtuples do
    # that while modules load) as unhandled even when it was caught, and then ends the process by SIGINT
    # instead of the exit status. Leave now, with everything written out; the finally blocks have run.
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(EXIT_INTERRUPTED)


if __name__ == "__main__":
    sys.exit(main())
