"""Line and point plots drawn in the terminal with braille dots (2 x 4 dots a character cell).

`render_plot` is pure (numpy in, Rich Text out) and fast enough to redraw three 10-second, 100 Hz plots ten
times a second; `Plot` is the Textual widget around it. Axes: the y range is labelled at the top, middle and
bottom, the x range under the plot; a log axis plots log10 of the values and labels decades.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from rich.segment import Segment
from rich.style import Style
from rich.text import Text
from textual.strip import Strip
from textual.widget import Widget

F64 = npt.NDArray[np.float64]
# braille dot bits by (row 0..3, column 0..1) inside a cell (Unicode U+2800 block)
_DOT_BITS = np.array([[0x01, 0x08], [0x02, 0x10], [0x04, 0x20], [0x40, 0x80]], dtype=np.int64)
Y_LABEL_W = 9


@dataclass(frozen=True)
class Series:
    """One curve: x and y of the same length (NaNs are skipped), drawn in a Rich colour."""

    x: F64
    y: F64
    color: str
    label: str = ""
    points: bool = False  # markers only, no connecting line (a scatter)


def _fmt(v: float, log: bool, span: float = 1.0) -> str:
    if log:
        return f"1e{v:.0f}" if float(v).is_integer() else f"{10**v:.2g}"
    if abs(v) <= abs(span) * 1e-6:
        return "0"
    a = abs(v)
    if a >= 1000 or a < 0.01:
        return f"{v:.1e}"
    return f"{v:.3g}" if a < 10 else f"{v:.1f}"


def _range(values: list[F64], fixed: tuple[float, float] | None, *, pad: bool = True) -> tuple[float, float]:
    if fixed is not None:
        return fixed
    finite = [v[np.isfinite(v)] for v in values]
    finite = [v for v in finite if v.size]
    if not finite:
        return (0.0, 1.0)
    low = min(float(v.min()) for v in finite)
    high = max(float(v.max()) for v in finite)
    if high - low < 1e-12:
        half = max(abs(low) * 0.01, 1e-6)
        return (low - half, high + half)
    margin = (high - low) * 0.05 if pad else 0.0
    return (low - margin, high + margin)


def _dots(s_x: F64, s_y: F64, dot_w: int, dot_h: int, points: bool) -> npt.NDArray[np.bool_]:
    """A (dot_h, dot_w) mask of the dots one series sets; x and y already scaled to 0..1 and finite."""
    grid = np.zeros((dot_h, dot_w), dtype=bool)
    if s_x.size == 0:
        return grid
    col = np.clip((s_x * (dot_w - 1)).round().astype(np.int64), 0, dot_w - 1)
    row = np.clip(((1.0 - s_y) * (dot_h - 1)).round().astype(np.int64), 0, dot_h - 1)
    if points or s_x.size == 1:
        grid[row, col] = True
        return grid
    if s_x.size < 2 * dot_w:  # few points: add the line between them, one per dot column
        order = np.argsort(s_x, kind="stable")
        dense_x = np.linspace(s_x[order[0]], s_x[order[-1]], 2 * dot_w)
        dense_y = np.interp(dense_x, s_x[order], s_y[order])
        col = np.r_[col, np.clip((dense_x * (dot_w - 1)).round().astype(np.int64), 0, dot_w - 1)]
        row = np.r_[row, np.clip(((1.0 - dense_y) * (dot_h - 1)).round().astype(np.int64), 0, dot_h - 1)]
    # a line: per dot column the span of rows its points cover, joined to the previous column's last row
    order = np.argsort(col, kind="stable")
    col, row = col[order], row[order]
    starts = np.flatnonzero(np.r_[True, col[1:] != col[:-1]])
    cols = col[starts]
    low = np.minimum.reduceat(row, starts)
    high = np.maximum.reduceat(row, starts)
    last = row[np.r_[starts[1:] - 1, row.size - 1]]
    prev_last = np.r_[last[0], last[:-1]]
    low = np.minimum(low, prev_last)
    high = np.maximum(high, prev_last)
    rows = np.arange(dot_h)[:, None]
    grid[:, cols] = (rows >= low[None, :]) & (rows <= high[None, :])
    return grid


Runs = list[list[tuple[str, str]]]  # per line, (text, style) runs: a style once for each stretch of one colour


def plot_runs(
    series: Sequence[Series],
    width: int,
    height: int,
    *,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    log_x: bool = False,
    log_y: bool = False,
    x_unit: str = "",
) -> Runs:
    """The plot as `height` lines of `width` cells (y labels on the left, x labels on the last line), each line
    as runs of text in one style: a redraw styles a few dozen runs, not every cell."""
    plot_w, plot_h = max(2, width - Y_LABEL_W), max(1, height - 1)
    dot_w, dot_h = plot_w * 2, plot_h * 4

    def tx(a: F64, log: bool) -> F64:
        a = np.asarray(a, dtype=np.float64)
        if not log:
            return a
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(a > 0, np.log10(np.where(a > 0, a, 1.0)), np.nan)

    xs = [tx(s.x, log_x) for s in series]
    ys = [tx(s.y, log_y) for s in series]

    def fixed(r: tuple[float, float] | None, log: bool) -> tuple[float, float] | None:
        if r is None:
            return None
        a = tx(np.array(r, dtype=np.float64), log)
        return (float(a[0]), float(a[1]))

    # a log axis spans whole decades (no margin); a linear one gets 5 % either side
    x0, x1 = _range(xs, fixed(x_range, log_x), pad=not log_x)
    y0, y1 = _range(ys, fixed(y_range, log_y), pad=not log_y)
    if log_y:
        y0, y1 = math.floor(y0 + 1e-9), math.ceil(y1 - 1e-9)
    if log_x:
        x0, x1 = math.floor(x0 + 1e-9), math.ceil(x1 - 1e-9)
    cell_bits = np.zeros((plot_h, plot_w), dtype=np.int64)
    cell_color: list[list[str | None]] = [[None] * plot_w for _ in range(plot_h)]
    for s, x, y in zip(series, xs, ys, strict=True):
        ok = np.isfinite(x) & np.isfinite(y)
        sx = (x[ok] - x0) / (x1 - x0) if x1 > x0 else np.zeros(int(ok.sum()))
        sy = (y[ok] - y0) / (y1 - y0) if y1 > y0 else np.zeros(int(ok.sum()))
        inside = (sx >= 0) & (sx <= 1) & (sy >= 0) & (sy <= 1)
        grid = _dots(sx[inside], sy[inside], dot_w, dot_h, s.points)
        bits = (grid.reshape(plot_h, 4, plot_w, 2) * _DOT_BITS[None, :, None, :]).sum(axis=(1, 3))
        for r, c in zip(*np.nonzero(bits), strict=True):
            cell_color[r][c] = s.color
        cell_bits |= bits
    y_span, x_span = y1 - y0, x1 - x0
    labels = {
        0: _fmt(y1, log_y, y_span),
        plot_h // 2: _fmt((y0 + y1) / 2, log_y, y_span),
        plot_h - 1: _fmt(y0, log_y, y_span),
    }
    lines: Runs = []
    for r in range(plot_h):
        line = [(f"{labels.get(r, ''):>{Y_LABEL_W - 1}}" + ("┤" if r in labels else "│"), "dim")]
        chars = [chr(0x2800 + int(b)) if b else " " for b in cell_bits[r]]
        colors = [c or "" for c in cell_color[r]]
        start = 0
        for c in range(1, plot_w + 1):
            if c == plot_w or colors[c] != colors[start]:
                line.append(("".join(chars[start:c]), colors[start]))
                start = c
        lines.append(line)
    left, right = _fmt(x0, log_x, x_span), f"{_fmt(x1, log_x, x_span)} {x_unit}".rstrip()
    mid = _fmt((x0 + x1) / 2, log_x, x_span) if plot_w > len(left) + len(right) + 12 else ""
    gap = plot_w - len(left) - len(right) - len(mid)
    axis = left + " " * (gap // 2) + mid + " " * (gap - gap // 2) + right
    lines.append([(" " * Y_LABEL_W + axis[: max(0, width - Y_LABEL_W)], "dim")])
    return lines


def render_plot(
    series: Sequence[Series],
    width: int,
    height: int,
    *,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
    log_x: bool = False,
    log_y: bool = False,
    x_unit: str = "",
) -> Text:
    """The plot as Rich Text: `height` lines of `width` cells (plot_runs, joined)."""
    runs = plot_runs(series, width, height, x_range=x_range, y_range=y_range, log_x=log_x, log_y=log_y, x_unit=x_unit)
    text = Text(no_wrap=True, overflow="crop")
    for i, line in enumerate(runs):
        for chunk, style in line:
            text.append(chunk, style=style)
        if i < len(runs) - 1:
            text.append("\n")
    return text


class Plot(Widget):
    """A plot that redraws itself at its size; set_data() replaces what it shows."""

    DEFAULT_CSS = """
    Plot { height: 1fr; min-height: 4; border: round $surface-lighten-2; padding: 0; }
    """

    def __init__(self, title: str = "", *, id: str | None = None, x_unit: str = "") -> None:
        super().__init__(id=id)
        self.border_title = title
        self.series: tuple[Series, ...] = ()
        self.x_range: tuple[float, float] | None = None
        self.y_range: tuple[float, float] | None = None
        self.log_x = False
        self.log_y = False
        self.x_unit = x_unit
        self.draws = 0  # how many times the plot was drawn (the live view's update rate is measured on it)
        self._version = 0  # set_data() counts up: the strips are made again for new data or a new size
        self._drawn: tuple[int, int, int] | None = None
        self._strips: list[Strip] = []
        self._styles: dict[tuple[Style, str], Style] = {}

    def set_data(
        self,
        series: Sequence[Series],
        *,
        x_range: tuple[float, float] | None = None,
        y_range: tuple[float, float] | None = None,
        log_x: bool = False,
        log_y: bool = False,
        subtitle: str = "",
    ) -> None:
        self.series = tuple(series)
        self.x_range, self.y_range, self.log_x, self.log_y = x_range, y_range, log_x, log_y
        self.border_subtitle = subtitle
        self._version += 1
        self.refresh()

    def legend(self) -> Text:
        text = Text()
        for s in self.series:
            if s.label:
                text.append(f" {s.label} ", style=f"bold {s.color}")
        return text

    def render_line(self, y: int) -> Strip:
        """One line of the plot, from strips made once a redraw (a style per run, looked up once): the
        compositor's share of a redraw stays small at the live view's rate."""
        size = self.content_size
        key = (size.width, size.height, self._version)
        if key != self._drawn:
            self._drawn = key
            self.draws += 1
            runs = plot_runs(
                self.series,
                size.width,
                size.height,
                x_range=self.x_range,
                y_range=self.y_range,
                log_x=self.log_x,
                log_y=self.log_y,
                x_unit=self.x_unit,
            )
            base = self.rich_style
            self._strips = [
                Strip([Segment(chunk, self._style(base, style)) for chunk, style in line]).crop_extend(
                    0, size.width, base
                )
                for line in runs
            ]
        if 0 <= y < len(self._strips):
            return self._strips[y]
        return Strip.blank(size.width, self.rich_style)

    def _style(self, base: Style, name: str) -> Style:
        cached = self._styles.get((base, name))
        if cached is None:
            cached = self._styles[(base, name)] = base + Style.parse(name) if name else base
        return cached
