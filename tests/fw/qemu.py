"""The firmware core's ARM binary on an emulated Cortex-M3: QEMU's mps2-an385 (firmware_proto/fw/target/mps2_*.c).

    elf = build_mps2(tmp_path)                                   # make qemu-elf into tmp_path
    board = QemuBoard.start(elf, sensors=feed, load=True)        # UART0 on a pty, records through semihosting
    with DeviceSession(board.path) as s: ...
    board.load_lines()                                           # what the firmware printed (--load)
    board.stop()

QEMU prints `char device redirected to /dev/pts/N (label serial0)` once its pty exists; the firmware's own
lines (its load figures, a fatal error) come through semihosting on the same stdout. A reader thread keeps
every line, so a test waits on a condition variable for the line it needs instead of sleeping.
"""

from __future__ import annotations

import re
import shutil
import signal
import subprocess
import threading
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.fw.device import START_S, STOP_S, make, wait_until_ready

PTY_LINE = re.compile(r"char device redirected to (/dev/pts/\d+) \(label serial0\)")
LOAD_LINE = re.compile(
    r"^load periods=(\d+) busy_ticks=(\d+) core_ticks=(\d+) max_period_ticks=(\d+) tick_ns=(\d+) "
    r"streaming=([01]) stack_bytes=(\d+)$"
)


def qemu_binary() -> str:
    path = shutil.which("qemu-system-arm")
    if path is None:
        pytest.fail("qemu-system-arm not found: install Debian's qemu-system-arm (tools/test.sh does)")
    return path


def build_mps2(build_dir: Path) -> Path:
    """Builds the core for QEMU's mps2-an385 into build_dir; returns the ELF."""
    make(build_dir, "qemu-elf")
    elf = build_dir / "fwarm" / "hs_fw_mps2.elf"
    assert elf.is_file(), f"make qemu-elf did not produce {elf}"
    return elf


@dataclass(frozen=True)
class Load:
    """One of the firmware's load lines: sums over `periods` sample periods, in instructions when QEMU runs
    with -icount shift=0 (one instruction per ns; a tick is tick_ns of them)."""

    periods: int
    busy_insn: int
    core_insn: int
    max_period_insn: int
    streaming: bool
    stack_bytes: int

    @staticmethod
    def parse(line: str) -> Load | None:
        m = LOAD_LINE.match(line)
        if m is None:
            return None
        periods, busy, core, worst, tick_ns, streaming, stack = (int(g) for g in m.groups())
        return Load(periods, busy * tick_ns, core * tick_ns, worst * tick_ns, streaming == 1, stack)


class QemuBoard:
    """qemu-system-arm running the mps2 image; `path` is its UART0's pty."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.proc = proc
        self.path = ""
        self.lines: list[str] = []
        self.ended = False  # QEMU's stdout closed: it exited
        self._cond = threading.Condition()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    @classmethod
    def start(
        cls,
        elf: Path,
        *,
        sensors: Path | None = None,
        uid: bytes | None = None,
        load: bool = False,
        icount: bool = False,
        hang_at_s: int | None = None,
    ) -> QemuBoard:
        """Starts QEMU and returns once the firmware answers HELLO on the pty.

        icount: one instruction per nanosecond of emulated time (-icount shift=0), so the firmware's load
        figures count instructions; the emulated clock still follows the wall clock while the CPU sleeps.
        hang_at_s: the main loop hangs this long after power-on, once (the watchdog's test).
        """
        args = ["hs_fw_mps2"]
        if sensors is not None:
            if " " in str(sensors):
                raise ValueError(f"{sensors}: QEMU joins the semihosting arguments with spaces")
            args += ["--sensors", str(sensors)]
        if uid is not None:
            args += ["--uid", uid.hex()]
        if load:
            args.append("--load")
        if hang_at_s is not None:
            args += ["--hang-at-s", str(hang_at_s)]
        # the firmware's lines through a stdio chardev: unbuffered, where QEMU's own stdout is not on a pipe
        semihosting = "enable=on,target=native,chardev=semi," + ",".join("arg=" + a.replace(",", ",,") for a in args)
        cmd = [qemu_binary(), "-M", "mps2-an385", "-nographic", "-monitor", "none", "-serial", "pty"]
        cmd += ["-kernel", str(elf), "-chardev", "stdio,id=semi", "-semihosting-config", semihosting]
        if icount:
            cmd += ["-icount", "shift=0"]
        pipes = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE}
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, text=True, **pipes)
        board = cls(proc)
        try:
            line = board.wait_line(lambda s: PTY_LINE.search(s) is not None, START_S, "QEMU's pty line")
            match = PTY_LINE.search(line)
            assert match is not None
            board.path = match.group(1)
            wait_until_ready(board.path, START_S)
        except BaseException:
            board.stop()
            raise
        return board

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._cond:
                self.lines.append(line.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self.ended = True
            self._cond.notify_all()

    def wait_line(self, predicate: object, timeout_s: float, what: str, start: int = 0) -> str:
        """The first line from index `start` on for which predicate(line) holds."""
        assert callable(predicate)
        seen = start
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    if predicate(line):
                        return line
                seen = len(self.lines)
                if self.ended:
                    self.proc.wait()
                    err = self.proc.stderr.read() if self.proc.stderr else ""
                    pytest.fail(f"QEMU exited ({self.proc.returncode}) before {what}: {err}\n" + "\n".join(self.lines))
                if not self._cond.wait(timeout_s):
                    pytest.fail(f"no {what} from QEMU within {timeout_s:g} s:\n" + "\n".join(self.lines))

    def loads(self) -> list[Load]:
        with self._cond:
            return [x for x in (Load.parse(s) for s in self.lines) if x is not None]

    def wait_loads(self, predicate: object, timeout_s: float, what: str) -> list[Load]:
        """Waits until predicate(all load lines so far) holds; returns them."""
        assert callable(predicate)
        with self._cond:
            while not predicate(self.loads()):
                if self.ended:
                    pytest.fail(f"QEMU exited ({self.proc.wait()}) before {what}:\n" + "\n".join(self.lines))
                if not self._cond.wait(timeout_s):
                    pytest.fail(f"no {what} within {timeout_s:g} s:\n" + "\n".join(self.lines))
            return self.loads()

    def stop(self) -> int:
        """SIGTERM (QEMU stops at once), then wait; the exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=STOP_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._reader.join(timeout=STOP_S)
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()
        return self.proc.returncode
