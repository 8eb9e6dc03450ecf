"""The braille plot renderer: size, axes, connected lines, log decades, what is skipped."""

from __future__ import annotations

import numpy as np
import pytest

from hilstation.tui.plot import Y_LABEL_W, Series, render_plot


def cells(text: object) -> list[str]:
    return str(text.plain).split("\n")  # type: ignore[attr-defined]


@pytest.mark.parametrize(("width", "height"), [(40, 5), (80, 12), (120, 20)])
def test_the_plot_fills_exactly_its_size(width: int, height: int) -> None:
    t = np.linspace(-10, 0, 1000)
    lines = cells(render_plot([Series(t, np.sin(t), "red")], width, height, x_range=(-10, 0), x_unit="s"))
    assert len(lines) == height
    assert all(len(line) <= width for line in lines)
    assert lines[-1].split() == ["-10.0", "-5", "0", "s"] or lines[-1].split()[0] == "-10.0"


@pytest.mark.parametrize("decades", [(-2, 2.18), (-3, 0.5), (0.3, 4)])
def test_a_log_axis_spans_the_whole_decades_of_the_data(decades: tuple[float, float]) -> None:
    tau = np.logspace(decades[0], decades[1], 50)
    lines = cells(render_plot([Series(tau, 1 / np.sqrt(tau), "red")], 70, 8, log_x=True, log_y=True))
    low, high = int(np.floor(decades[0] + 1e-9)), int(np.ceil(decades[1] - 1e-9))
    axis = lines[-1].split()
    assert axis[0] == f"1e{low}" and axis[-1] == f"1e{high}"


def test_a_line_is_connected_across_every_column_even_from_few_points() -> None:
    x = np.array([0.0, 1.0])
    y = np.array([0.0, 1.0])
    lines = cells(render_plot([Series(x, y, "red")], 60, 10, x_range=(0, 1), y_range=(0, 1)))[:-1]
    plot_columns = [line[Y_LABEL_W:] for line in lines]
    used = {i for line in plot_columns for i, ch in enumerate(line) if ch.strip()}
    assert used == set(range(len(plot_columns[0])))  # no gap anywhere along the diagonal


def test_points_are_not_joined_and_nan_and_outside_values_are_skipped() -> None:
    x = np.array([0.0, 0.5, 1.0, np.nan, 5.0])
    y = np.array([0.0, np.nan, 1.0, 1.0, 0.5])
    lines = cells(render_plot([Series(x, y, "red", points=True)], 60, 10, x_range=(0, 1)))[:-1]
    marks = sum(1 for line in lines for ch in line[Y_LABEL_W:] if ch.strip())
    assert marks == 2  # (0, 0) and (1, 1): the NaNs and x = 5 (outside the range) are not drawn


def test_an_empty_or_flat_series_still_draws_axes() -> None:
    assert len(cells(render_plot([], 40, 6))) == 6
    flat = cells(render_plot([Series(np.arange(10.0), np.full(10, 3.0), "red")], 40, 6))
    assert any(ch.strip() for line in flat[:-1] for ch in line[Y_LABEL_W:])
