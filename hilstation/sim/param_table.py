"""The firmware's parameter table: validation, transactions, generation counter, flash comparison.

Pure logic (no I/O, no clock): the firmware passes in what happened and gets result codes back, exactly
as PROTOCOL.md sections 5.1-5.3 specify.
"""

from __future__ import annotations

from dataclasses import dataclass

from hilstation.protocol import PARAM_SPECS, PARAMS_BY_ID, staged_crc
from hilstation.protocol.messages import ParamDescription, ParamFlag, ParamType, ParamValue, ResultCode
from hilstation.protocol.paramspec import ParamSpec

_BY_INDEX = PARAM_SPECS
PERSISTENT_IDS = tuple(s.id for s in PARAM_SPECS if s.flags & ParamFlag.PERSIST)


@dataclass(frozen=True, slots=True)
class SetOutcome:
    result: ResultCode
    spec: ParamSpec | None
    value_bits: int  # staged value if staged, else the active value
    staged: bool
    changed_ids: tuple[int, ...]  # parameters whose active value changed (empty when staged/refused)


@dataclass(frozen=True, slots=True)
class TxnOutcome:
    result: ResultCode
    staged_count: int
    staged_crc: int
    changed_ids: tuple[int, ...]


class ParamTable:
    """Active values, the open transaction's staged values, and what flash holds."""

    def __init__(self, flash_values: dict[int, int] | None = None) -> None:
        self.defaults = {s.id: s.default_bits for s in PARAM_SPECS}
        self.active = dict(self.defaults)
        self.flash_values = dict(self.defaults)
        if flash_values:
            for pid, bits in flash_values.items():
                # unknown ids are ignored, out-of-range values keep their default (PROTOCOL.md 5.4)
                spec = PARAMS_BY_ID.get(pid)
                if spec is not None and spec.flags & ParamFlag.PERSIST and spec.in_range(bits):
                    self.active[pid] = bits
                    self.flash_values[pid] = bits
        self.generation = 0
        self.txn_id = 0  # 0: no transaction open
        self.staged: dict[int, tuple[ParamType, int]] = {}
        self.last_commit: tuple[int, TxnOutcome] | None = None

    # -- reading ------------------------------------------------------------------------------------

    @staticmethod
    def spec_at(index: int) -> ParamSpec | None:
        return _BY_INDEX[index] if 0 <= index < len(_BY_INDEX) else None

    @property
    def txn_open(self) -> bool:
        return self.txn_id != 0

    @property
    def dirty(self) -> bool:
        """Active persistent values differ from what a boot would load."""
        return any(self.active[pid] != self.flash_values[pid] for pid in PERSISTENT_IDS)

    def value_flags(self, pid: int) -> int:
        flags = 0
        if pid in self.staged and self.staged[pid][1] != self.active[pid]:
            flags |= 1
        if pid in self.flash_values and self.active[pid] != self.flash_values[pid]:
            flags |= 2
        return flags

    # -- writing ------------------------------------------------------------------------------------

    def describe(self, index: int) -> ParamDescription:
        """PARAM_DESCRIBE's answer for the parameter at this index of the schema."""
        spec = self.spec_at(index)
        if spec is None:
            return ParamDescription(index=index, result=ResultCode.UNKNOWN_PARAM)
        return ParamDescription(
            index=index,
            result=ResultCode.OK,
            param_type=spec.type,
            param_id=spec.id,
            param_flags=int(spec.flags),
            min_bits=spec.min_bits,
            max_bits=spec.max_bits,
            default_bits=spec.default_bits,
            name=spec.name,
            unit=spec.unit,
        )

    def value_of(self, pid: int) -> ParamValue:
        """PARAM_GET's answer: the active value of the parameter with this id."""
        spec = PARAMS_BY_ID.get(pid)
        if spec is None:
            return ParamValue(param_id=pid, result=ResultCode.UNKNOWN_PARAM, generation=self.generation)
        return ParamValue(
            param_id=pid,
            result=ResultCode.OK,
            param_type=spec.type,
            value_bits=self.active[pid],
            generation=self.generation,
            value_flags=self.value_flags(pid),
        )

    def _apply(self, values: dict[int, int]) -> tuple[int, ...]:
        changed = tuple(pid for pid, bits in sorted(values.items()) if self.active[pid] != bits)
        if changed:
            self.active.update(values)
            self.generation = (self.generation + 1) & 0xFFFF
        return changed

    def set(self, pid: int, ptype: int, bits: int, *, busy: bool = False) -> SetOutcome:
        spec = PARAMS_BY_ID.get(pid)
        if spec is None:
            return SetOutcome(ResultCode.UNKNOWN_PARAM, None, 0, False, ())
        current = self.staged[pid][1] if pid in self.staged else self.active[pid]
        if busy:
            return SetOutcome(ResultCode.BUSY, spec, current, False, ())
        if spec.flags & ParamFlag.READ_ONLY:
            return SetOutcome(ResultCode.READ_ONLY, spec, current, False, ())
        if ptype != spec.type:
            return SetOutcome(ResultCode.WRONG_TYPE, spec, current, False, ())
        if not spec.in_range(bits):
            return SetOutcome(ResultCode.OUT_OF_RANGE, spec, current, False, ())
        if self.txn_open:
            self.staged[pid] = (spec.type, bits)
            return SetOutcome(ResultCode.OK, spec, bits, True, ())
        changed = self._apply({pid: bits})
        return SetOutcome(ResultCode.OK, spec, bits, False, changed)

    def begin(self, txn_id: int) -> TxnOutcome:
        if txn_id == 0:
            return self._txn(ResultCode.BAD_ARGUMENT)
        if self.txn_open and self.txn_id != txn_id:
            return self._txn(ResultCode.TRANSACTION_OPEN)
        if not self.txn_open:
            self.txn_id = txn_id
            self.staged = {}
        return self._txn(ResultCode.OK)

    def commit(self, txn_id: int, host_crc: int) -> TxnOutcome:
        if self.last_commit is not None and self.last_commit[0] == txn_id and not self.txn_open:
            return self.last_commit[1]  # the host retried a commit whose reply it lost
        if not self.txn_open or self.txn_id != txn_id:
            return self._txn(ResultCode.NO_TRANSACTION)
        crc = staged_crc(self.staged)
        if crc != host_crc:
            return self._txn(ResultCode.CRC_MISMATCH)
        count = len(self.staged)
        changed = self._apply({pid: bits for pid, (_, bits) in self.staged.items()})
        outcome = TxnOutcome(ResultCode.OK, count, crc, changed)
        self.txn_id, self.staged = 0, {}
        self.last_commit = (txn_id, TxnOutcome(ResultCode.OK, count, crc, ()))
        return outcome

    def abort(self, txn_id: int) -> TxnOutcome:
        if not self.txn_open or self.txn_id != txn_id:
            return self._txn(ResultCode.NO_TRANSACTION)
        self.txn_id, self.staged = 0, {}
        return self._txn(ResultCode.OK)

    def abort_any(self) -> None:
        """The transaction timed out (host gone)."""
        self.txn_id, self.staged = 0, {}

    def load_defaults(self) -> tuple[int, ...]:
        return self._apply({pid: bits for pid, bits in self.defaults.items() if pid in PERSISTENT_IDS})

    def persistent_values(self) -> dict[int, int]:
        return {pid: self.active[pid] for pid in PERSISTENT_IDS}

    def saved(self) -> None:
        self.flash_values.update(self.persistent_values())

    def _txn(self, result: ResultCode) -> TxnOutcome:
        return TxnOutcome(result, len(self.staged), staged_crc(self.staged), ())
