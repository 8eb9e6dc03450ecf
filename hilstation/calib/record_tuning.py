"""The calibration record's tuning section, typed (docs/calibration-record.md: `hilstation tune`'s report; pure).

What other modules read of it is a field here (the objective, the budgets, the paper's and the winner's
chains with their figures, each filter's best); the rest of the tune report (its Pareto axes, manoeuvres,
verdict, frequency responses) is kept as it was read and written back unchanged.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from hilstation.calib.record_json import Fields, JsonValue, Kept, emit

# the filter chain's parameters (names of firmware_proto/params.toml) and the figures the tuner measured
CHAIN_NUMBERS = ("cf_b", "cf_ki")
CHAIN_INTEGERS = ("fusion", "gyro_median_len", "gyro_avg_len", "accel_median_len", "accel_avg_len")
_FIGURES = (
    "sigma_pitch_deg",
    "sigma_roll_deg",
    "track_rms_deg",
    "settling_s",
    "gyro_delay_s",
    "accel_delay_s",
    "tracking_deg",
)


@dataclass(frozen=True)
class TunedChain:
    """One filter chain the tuner evaluated: its parameters (b, ki, fusion and window lengths in samples; None
    where the record has none: fusion and cf_ki are absent from records made before the bias integrator)
    and its figures: the stationary sigmas, tracking error and delays (deg, s; settling_s None: not reached)."""

    cf_b: float | None
    cf_ki: float | None
    fusion: int | None
    gyro_median_len: int | None
    gyro_avg_len: int | None
    accel_median_len: int | None
    accel_avg_len: int | None
    sigma_pitch_deg: float | None
    sigma_roll_deg: float | None
    track_rms_deg: float | None
    settling_s: float | None
    gyro_delay_s: float | None
    accel_delay_s: float | None
    tracking_deg: float | None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> TunedChain:
        b, ki = (f.number(k) for k in CHAIN_NUMBERS)
        fusion, gm, ga, am, aa = (f.integer(k) for k in CHAIN_INTEGERS)
        sp, sr, track, settling, gd, ad, tracking = (f.number(k) for k in _FIGURES)
        return cls(b, ki, fusion, gm, ga, am, aa, sp, sr, track, settling, gd, ad, tracking, f.kept())

    def chain_values(self) -> dict[str, float]:
        """The chain's parameters the record gives, by name (params.toml's units)."""
        names = (*CHAIN_NUMBERS, *CHAIN_INTEGERS)
        return {k: v for k in names if (v := getattr(self, k)) is not None}

    @property
    def windows(self) -> tuple[int | None, int | None, int | None, int | None]:
        """gyro median, gyro average, accelerometer median, accelerometer average lengths (samples)."""
        return (self.gyro_median_len, self.gyro_avg_len, self.accel_median_len, self.accel_avg_len)

    def to_json(self) -> dict[str, JsonValue]:
        names = (*CHAIN_NUMBERS, *CHAIN_INTEGERS, *_FIGURES)
        return emit({k: getattr(self, k) for k in names}, self.kept)


def _chain(f: Fields, key: str) -> TunedChain | None:
    inner = f.object(key)
    return None if inner is None else TunedChain.from_json(inner)


def _budgets(f: Fields) -> dict[str, float | None]:
    inner = f.object("budgets")
    return {} if inner is None else {name: inner.number(name) for name in inner.names()}


def _by_fusion(f: Fields) -> dict[str, TunedChain | None]:
    inner = f.object("by_fusion")
    return {} if inner is None else {name: _chain(inner, name) for name in inner.names()}


@dataclass(frozen=True)
class TuningSection:
    """`hilstation tune`'s report as the record keeps it: the objective (its sentence), the budgets it was held
    to (None: no budget), how many combinations of which capture it searched in how long (s), the capture's
    sample period (s), the paper's configuration and the winner, each filter's best (by_fusion, None where
    none met the budgets), why the winner won and where the calibration it applied came from."""

    objective: str | None
    budgets: Mapping[str, float | None]
    combinations: int | None
    capture: str | None
    seconds: float | None
    sample_period_s: float | None
    paper: TunedChain | None
    winner: TunedChain | None
    by_fusion: Mapping[str, TunedChain | None]
    why: str | None
    source_of_calibration: str | None
    kept: Kept = field(default_factory=Kept, repr=False)

    @classmethod
    def from_json(cls, f: Fields) -> TuningSection:
        return cls(
            objective=f.text("objective"),
            budgets=_budgets(f),
            combinations=f.integer("combinations"),
            capture=f.text("capture"),
            seconds=f.number("seconds"),
            sample_period_s=f.number("sample_period_s"),
            paper=_chain(f, "paper"),
            winner=_chain(f, "winner"),
            by_fusion=_by_fusion(f),
            why=f.text("why"),
            source_of_calibration=f.text("source_of_calibration"),
            kept=f.kept(),
        )

    def to_json(self) -> dict[str, JsonValue]:
        paper, winner = self.paper, self.winner
        return emit(
            {
                "objective": self.objective,
                "budgets": dict(self.budgets),
                "combinations": self.combinations,
                "capture": self.capture,
                "seconds": self.seconds,
                "sample_period_s": self.sample_period_s,
                "paper": None if paper is None else paper.to_json(),
                "winner": None if winner is None else winner.to_json(),
                "by_fusion": {k: None if c is None else c.to_json() for k, c in self.by_fusion.items()},
                "why": self.why,
                "source_of_calibration": self.source_of_calibration,
            },
            self.kept,
        )
