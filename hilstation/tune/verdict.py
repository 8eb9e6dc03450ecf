"""The tuner's verdict against the paper's configuration: what the chosen combination gains, which budgets it
keeps, and what it gives up for them (pure).

A verdict that states only the gains hides the trade: on the paper board the tracking winner recovers from
drift in 7.8 s against the paper's 2.6 s and has no pre-filter left. So every measured quality in which the
chosen combination is worse than the paper's is named, with both values, and so is every pre-filter it turns
off (a window of 1 sample: what a median would reject, a spike or a vibration burst, passes unfiltered).
"""

from __future__ import annotations

from dataclasses import dataclass

from hilstation.tune.search import Candidate

# (attribute, words, unit, format, scale to the unit): every quality the search measures, lower is better
_QUALITIES = (
    ("sigma_pitch_deg", "stationary pitch sigma", "deg", ".4f", 1.0),
    ("sigma_roll_deg", "stationary roll sigma", "deg", ".4f", 1.0),
    ("tracking_deg", "tracking error", "deg", ".3f", 1.0),
    ("settling_s", "drift recovery (settling)", "s", ".2f", 1.0),
    ("gyro_delay_s", "gyro delay", "ms", ".0f", 1000.0),
    ("accel_delay_s", "accelerometer delay", "ms", ".0f", 1000.0),
)
# what each objective budgets (kept no worse than the paper's unless the user relaxed a budget)
_BUDGETED = {
    "tracking": (("sigma_pitch_deg", "sigma_roll_deg", "gyro_delay_s", "accel_delay_s"), "sigma and each path's delay"),
    "stationary": (("settling_s", "gyro_delay_s", "accel_delay_s"), "settling and delay"),
}
_HEADLINE = ("sigma_pitch_deg", "tracking_deg")  # stated first, better or worse
_WINDOWS = ("gyro median", "gyro average", "accelerometer median", "accelerometer average")
# rounding of the values compared: a difference below the printed precision is no difference
_SAME = 1e-9


@dataclass(frozen=True)
class Cost:
    """One thing the chosen combination gives up: in full (both values, their units) and brief (a narrow UI)."""

    full: str
    brief: str


@dataclass(frozen=True)
class Verdict:
    """The comparison with the paper's configuration. gains: the headline figures (pitch sigma, tracking
    error, each lower or higher in %); kept: the budgets no worse, in words, or None when one is worse;
    costs: each quality, manoeuvre and pre-filter in which the chosen combination is worse or gives one up."""

    gains: tuple[str, ...]
    kept: str | None
    costs: tuple[Cost, ...]

    @property
    def text(self) -> str:
        """One sentence: 'against the paper's configuration on this capture: ...; it gives up: ...'."""
        head = ", ".join(self.gains + ((self.kept + " no worse",) if self.kept else ()))
        tail = (
            f"; it gives up: {'; '.join(c.full for c in self.costs)}" if self.costs else "; nothing measured is worse"
        )
        return f"against the paper's configuration on this capture: {head}{tail}"

    @property
    def brief(self) -> str:
        """The same, shorter (a TUI pane): 'against the paper's: ...; gives up: drift recovery 7.81 s (paper's
        2.63 s), every pre-filter off'."""
        head = ", ".join(self.gains + ((self.kept + " no worse",) if self.kept else ()))
        tail = f"; gives up: {', '.join(c.brief for c in self.costs)}" if self.costs else "; nothing measured worse"
        return f"against the paper's: {head}{tail}"


def _percent(chosen: float, paper: float) -> float:
    return 100 * (1 - chosen / paper) if paper else 0.0


def _worse(chosen: float, paper: float) -> bool:
    return chosen > paper + _SAME * max(1.0, abs(paper))


def verdict(chosen: Candidate, paper: Candidate, objective: str) -> Verdict:
    """chosen against paper (both measured on the same capture); objective: "tracking" or "stationary"."""
    sigma = _percent(chosen.sigma_pitch_deg, paper.sigma_pitch_deg)
    track = _percent(chosen.tracking_deg, paper.tracking_deg)
    gains = (
        f"stationary pitch sigma {abs(sigma):.1f}% {'lower' if sigma >= 0 else 'higher'}",
        f"tracking error {abs(track):.0f}% {'lower' if track >= 0 else 'higher'}",
    )
    budgeted, kept_words = _BUDGETED[objective]
    worse = [q for q in _QUALITIES if _worse(getattr(chosen, q[0]), getattr(paper, q[0]))]
    kept = None if any(q[0] in budgeted for q in worse) else kept_words
    costs = []
    for name, words, unit, fmt, scale in worse:
        if name in _HEADLINE:
            continue
        c, p = f"{getattr(chosen, name) * scale:{fmt}} {unit}", f"{getattr(paper, name) * scale:{fmt}} {unit}"
        costs.append(Cost(f"{words} {c} against the paper's {p}", f"{words.split(' (')[0]} {c} (paper's {p})"))
    for (name, c_deg), (_, p_deg) in zip(chosen.tracking_per_manoeuvre, paper.tracking_per_manoeuvre, strict=False):
        if _worse(c_deg, p_deg):
            c, p = f"{c_deg:.3f} deg", f"{p_deg:.3f} deg"
            costs.append(Cost(f"tracking on {name} {c} against the paper's {p}", f"{name} {c} (paper's {p})"))
    costs += _prefilters_off(chosen, paper)
    return Verdict(gains, kept, tuple(costs))


def _prefilters_off(chosen: Candidate, paper: Candidate) -> list[Cost]:
    off = [name for name, c, p in zip(_WINDOWS, chosen.windows, paper.windows, strict=True) if c == 1 < p]
    if not off:
        return []
    windows = f"windows {'/'.join(map(str, chosen.windows))} against the paper's {'/'.join(map(str, paper.windows))}"
    medians = {"gyro median", "accelerometer median"}
    if len(off) == len(_WINDOWS):
        full = f"every pre-filter off ({windows} samples: a spike or vibration reaches the angle unfiltered)"
        return [Cost(full, "every pre-filter off")]
    which = " and the ".join(off)
    why = ": a spike is only averaged, no longer rejected" if medians <= set(off) else ""
    return [Cost(f"the {which} off ({windows} samples{why})", f"{', '.join(off)} off")]
