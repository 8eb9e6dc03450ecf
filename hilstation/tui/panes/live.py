"""2 Live: gyro, accelerometer and the board's pitch/roll over the last 10 s, the link's figures, LOG lines."""

from __future__ import annotations

import math
import time
from typing import ClassVar

import numpy as np
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Horizontal, Vertical
from textual.widgets import DataTable, RichLog

from hilstation.bench.live import WINDOW_S, LiveView
from hilstation.tui.panes.base import Pane, write_log
from hilstation.tui.plot import Plot, Series

FIGURES_EVERY_S = 0.2  # the figures table is brought up to date 5 times a second, the plots at every tick
AXIS_COLORS = ("red", "green", "dodger_blue1")
XYZ = " ".join(f"[{color}]{axis}[/]" for axis, color in zip("xyz", AXIS_COLORS, strict=True))  # the legend
FIGURES = (
    ("rate", "Hz"),
    ("samples", ""),
    ("lost", "samples"),
    ("gaps", ""),
    ("link errors", "frames"),
    ("board dropped", "samples"),
    ("generation", ""),
    ("uptime", "s"),
    ("rx ok/crc/frame", "frames"),
    ("tx highwater", "bytes"),
)


class LivePane(Pane):
    TITLE = "Live"
    PANE_ID = "live"
    HELP = "the live stream: gyro, accelerometer, pitch/roll, loss, link errors, STATUS and LOG"
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding(
            "f",
            "freeze",
            "freeze/follow",
            tooltip="freeze the plots and figures where they are, or follow the stream again",
        ),
        Binding("k", "clear_logs", "clear log", tooltip="clear the board's LOG lines shown"),
    ]

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self.frozen = False
        self._logs_shown = 0
        self._live_id = 0
        self._figures: dict[str, str] = {}
        self._figures_at = -math.inf

    def compose(self) -> ComposeResult:
        with Horizontal():
            with Vertical(id="plots"):
                yield Plot(f"gyro deg/s  {XYZ}", id="gyro-plot", x_unit="s")
                yield Plot(f"accel g  {XYZ}", id="accel-plot", x_unit="s")
                yield Plot("board [yellow]pitch[/] [magenta]roll[/] deg", id="angle-plot", x_unit="s")
            with Vertical(id="side"):
                yield DataTable(id="figures", show_cursor=False)
                # min_width: a line written before the log has its width wraps at its own width (default 78: wider than
                # the log at 80 columns, and cut off)
                yield RichLog(id="logs", max_lines=200, wrap=True, markup=False, min_width=20)

    def on_mount(self) -> None:
        table = self.query_one("#figures", DataTable)
        table.add_column("live", key="name", width=17)
        table.add_column("value", key="value", width=9)
        table.add_column("unit", key="unit", width=7)
        for name, unit in FIGURES:
            table.add_row(name, "-", unit, key=name)
        logs = self.query_one("#logs", RichLog)
        logs.border_title = "board LOG"
        logs.anchor()  # the newest line stays in sight when the window or the side column changes size

    def action_freeze(self) -> None:
        self.frozen = not self.frozen
        self.say("view frozen (f follows again)" if self.frozen else "following the stream")

    def action_clear_logs(self) -> None:
        self.query_one("#logs", RichLog).clear()

    def tick(self) -> None:
        link = self.link
        live = None if link is None else link.live
        if link is None or live is None or self.frozen:
            return
        if id(live) != self._live_id:  # a new link or a handed-over port: its LOG lines start anew
            self._live_id, self._logs_shown = id(live), 0
        view = live.view()
        self.show(view, link.link_errors)

    def show(self, v: LiveView, link_errors: int) -> None:
        x = (-WINDOW_S, 0.0)
        self.query_one("#gyro-plot", Plot).set_data(
            [Series(v.t_s, v.gyro_dps[:, i], AXIS_COLORS[i], "xyz"[i]) for i in range(3)],
            x_range=x,
            subtitle=_means(v.gyro_mean_dps, "+.3f"),
        )
        self.query_one("#accel-plot", Plot).set_data(
            [Series(v.t_s, v.accel_g[:, i], AXIS_COLORS[i], "xyz"[i]) for i in range(3)],
            x_range=x,
            subtitle=_means(v.accel_mean_g, "+.4f"),
        )
        last = (
            ""
            if not v.pitch_deg.size
            else f"pitch {v.pitch_deg[-1]:+.3f} sd {np.std(v.pitch_deg):.3f}  roll {v.roll_deg[-1]:+.3f}"
        )
        self.query_one("#angle-plot", Plot).set_data(
            [Series(v.t_s, v.pitch_deg, "yellow", "pitch"), Series(v.t_s, v.roll_deg, "magenta", "roll")],
            x_range=x,
            subtitle=last,
        )
        now = time.monotonic()
        if now - self._figures_at >= FIGURES_EVERY_S:
            # a changed cell has the table drawn again, every line of it: the figures a few times a second
            # (they are read, not watched) and only the ones that changed leave the redraws to the plots
            self._figures_at = now
            table = self.query_one("#figures", DataTable)
            for name, text in figure_texts(v, link_errors).items():
                if self._figures.get(name) != text:
                    self._figures[name] = text
                    table.update_cell(name, "value", text)
        logs = self.query_one("#logs", RichLog)
        new = min(v.log_total - self._logs_shown, len(v.logs))
        for line in v.logs[len(v.logs) - new :] if new > 0 else ():
            write_log(logs, f"{line.device_time_ms / 1000:9.3f} [{line.level}] {line.text}")
        self._logs_shown = v.log_total


def _means(values: tuple[float, float, float] | None, fmt: str) -> str:
    return "" if values is None else "mean " + " ".join(format(x, fmt) for x in values)


def figure_texts(v: LiveView, link_errors: int) -> dict[str, str]:
    s = v.status
    return {
        "rate": f"{v.rate_hz:.2f}",
        "samples": f"{v.samples:,}",
        "lost": f"{v.lost:,}",
        "gaps": f"{v.gaps:,}",
        "link errors": f"{link_errors:,}",
        "board dropped": "-" if s is None else f"{s.samples_dropped:,}",
        "generation": "-" if v.generation is None else str(v.generation),
        "uptime": "-" if s is None else f"{s.uptime_ms / 1000:.0f}",
        "rx ok/crc/frame": "-" if s is None else f"{s.rx_frames_ok}/{s.rx_crc_errors}/{s.rx_framing_errors}",
        "tx highwater": "-" if s is None else f"{s.tx_highwater_bytes}",
    }
