"""Emulated time: nanoseconds since power-on, from the instructions executed at the core clock of the moment.

The core counts one cycle per instruction (the Cortex-M3 takes 1-1.5 on average from the LPC1768's flash
accelerator: the emulated CPU is a little faster than the real one, never slower), and time a peripheral
makes the CPU wait for (a poll of an I2C transfer in flight, a sleep in WFI) is skipped to, not spun.
"""

from __future__ import annotations


class Clock:
    """The board's time. `cycles` counts executed instructions; `now_ns` adds them at `cclk_hz`."""

    def __init__(self, cclk_hz: float) -> None:
        self.cclk_hz = cclk_hz
        self.cycles = 0
        self._ns_at_mark = 0.0
        self._cycles_at_mark = 0
        self.skipped_ns = 0.0
        self.waited_ns = 0.0  # of which awake: the CPU polling a peripheral (a busy wait)

    @property
    def now_ns(self) -> float:
        return self._ns_at_mark + (self.cycles - self._cycles_at_mark) * 1e9 / self.cclk_hz

    def set_cclk(self, hz: float) -> None:
        """The core clock changes now (PLL0 connected, CCLKCFG written)."""
        self._mark()
        self.cclk_hz = hz

    def skip_to(self, t_ns: float, *, asleep: bool = False) -> None:
        """Time passes to t_ns without instructions: asleep in WFI, or (asleep=False) polling a peripheral, which
        counts as busy time, the cycles the CPU spins there."""
        now = self.now_ns
        if t_ns > now:
            self._mark()
            self._ns_at_mark = t_ns
            self.skipped_ns += t_ns - now
            if not asleep:
                self.waited_ns += t_ns - now

    def busy_cycles(self) -> float:
        """Cycles awake: the instructions and the busy waits at the clock of the moment (approximately)."""
        return self.cycles + self.waited_ns * self.cclk_hz / 1e9

    def cycles_until(self, t_ns: float) -> int:
        """Instructions that take the clock to t_ns (at least 1)."""
        return max(1, int((t_ns - self.now_ns) * self.cclk_hz / 1e9) + 1)

    def _mark(self) -> None:
        self._ns_at_mark = self.now_ns
        self._cycles_at_mark = self.cycles
