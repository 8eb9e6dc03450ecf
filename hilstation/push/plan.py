"""What a push will change: target values checked against the schema, and the diff against the board (pure)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from hilstation.errors import SchemaError, UsageError
from hilstation.protocol import PARAMS_BY_ID, PARAMS_BY_NAME, SCHEMA_HASH, from_bits, schema_lineage, staged_crc
from hilstation.protocol.paramspec import ParamSpec, format_bits


class PlanError(UsageError):
    """The record asks for something the schema does not allow; nothing was sent."""


@dataclass(frozen=True, slots=True)
class Change:
    """One parameter whose value on the board differs from the target."""

    spec: ParamSpec
    old_bits: int
    new_bits: int

    @property
    def old(self) -> float | int:
        return from_bits(self.spec.type, self.old_bits)

    @property
    def new(self) -> float | int:
        return from_bits(self.spec.type, self.new_bits)


def format_value(spec: ParamSpec, bits: int) -> str:
    """A value as a person reads it (f32 to its shortest round-trip digits)."""
    return format_bits(spec.type, bits)


def target_bits(
    parameters: Mapping[str, object], *, source: str, record_schema_hash: int | None = None
) -> dict[int, int]:
    """Parameter id -> value bits for every parameter the record sets, each checked against the schema.

    parameters: name -> value, in the units of firmware_proto/params.toml (deg/s, g, samples, ...).
    Raises PlanError naming the first parameter that is unknown, read-only, of the wrong type or out of range,
    or when the record was made for a parameter schema this one does not extend (a schema before parameters
    were added is fine: protocol/schema_lineage.py).
    """
    if record_schema_hash is not None and not schema_lineage.extends(record_schema_hash):
        raise PlanError(
            f"{source} was made for parameter schema 0x{record_schema_hash:08X}, this hilstation has "
            f"0x{SCHEMA_HASH:08X} (which does not extend it): re-run calibrate/tune with this version"
        )
    out: dict[int, int] = {}
    for name, value in sorted(parameters.items()):
        spec = PARAMS_BY_NAME.get(name)
        if spec is None:
            raise PlanError(f"{source}: unknown parameter {name!r} (not in firmware_proto/params.toml)")
        if spec.read_only:
            raise PlanError(f"{source}: {name} is read-only on the board and cannot be pushed")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise PlanError(f"{source}: {name} = {value!r} is not a number")
        try:
            out[spec.id] = spec.check(value)
        except SchemaError as exc:
            raise PlanError(f"{source}: {exc}; nothing was sent") from None
    if not out:
        raise PlanError(f"{source} holds no parameters to push")
    _check_thermal_range(parameters, source)
    return out


def _check_thermal_range(parameters: Mapping[str, object], source: str) -> None:
    """The thermal range the record gives must be one: t_min <= t_ref <= t_max (each in range on its own is
    checked above; a board given t_min above t_max would clip every sample to t_min)."""
    lo, ref, hi = (parameters.get(f"thermal_t_{k}_c") for k in ("min", "ref", "max"))
    if isinstance(lo, int | float) and isinstance(hi, int | float) and lo > hi:
        raise PlanError(f"{source}: thermal_t_min_c = {lo} is above thermal_t_max_c = {hi}; nothing was sent")
    if not isinstance(ref, int | float):
        return
    below = isinstance(lo, int | float) and ref < lo
    above = isinstance(hi, int | float) and ref > hi
    if below or above:
        raise PlanError(
            f"{source}: thermal_t_ref_c = {ref} lies outside thermal_t_min_c .. thermal_t_max_c "
            f"({lo} .. {hi}); nothing was sent"
        )


def plan_changes(current: Mapping[int, int], target: Mapping[int, int]) -> tuple[Change, ...]:
    """The parameters whose current bits differ from the target, ascending by id (bit-for-bit comparison)."""
    return tuple(
        Change(PARAMS_BY_ID[pid], current[pid], bits) for pid, bits in sorted(target.items()) if current[pid] != bits
    )


def expected_values(current: Mapping[int, int], changes: tuple[Change, ...]) -> dict[int, int]:
    """Every parameter's bits once the changes are in effect."""
    out = dict(current)
    out.update({c.spec.id: c.new_bits for c in changes})
    return out


def commit_crc(changes: tuple[Change, ...]) -> int:
    """The CRC of the staged set the host sends with TXN_COMMIT (PROTOCOL.md 5.3)."""
    return staged_crc({c.spec.id: (c.spec.type, c.new_bits) for c in changes})


def mismatches(expected: Mapping[int, int], read_back: Mapping[int, int]) -> tuple[str, ...]:
    """One line per parameter whose read-back bits differ from the expected ones."""
    out = []
    for pid, bits in sorted(expected.items()):
        got = read_back.get(pid)
        if got != bits:
            spec = PARAMS_BY_ID[pid]
            shown = "missing" if got is None else f"{format_value(spec, got)} (0x{got:08X})"
            out.append(f"{spec.name}: expected {format_value(spec, bits)} (0x{bits:08X}), read {shown}")
    return tuple(out)


def diff_table(changes: tuple[Change, ...]) -> list[str]:
    """The diff shown before anything is written: name, current, new, unit."""
    if not changes:
        return ["  no parameter differs: the board already runs these values"]
    width = max(len(c.spec.name) for c in changes)
    head = f"  {'parameter':<{width}}  {'current':>12}  {'new':>12}  unit"
    return [head] + [
        f"  {c.spec.name:<{width}}  {format_value(c.spec, c.old_bits):>12}  "
        f"{format_value(c.spec, c.new_bits):>12}  {c.spec.unit}"
        for c in changes
    ]
