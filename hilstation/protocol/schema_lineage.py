"""Which earlier parameter schemas this one extends (pure).

params.toml only ever grows: an id is never renumbered or reused, new parameters take new ids. A schema
made before some parameters were added is therefore this table cut after one of its ids, and its hash is the
CRC of that prefix. A record made for such a schema names only parameters that exist here unchanged (same
id, name, type, flags and range), so it can still be pushed and exported; one made for any other schema
cannot, since which of its values still mean the same is not known."""

from __future__ import annotations

from functools import cache

from hilstation.protocol.params_table import PARAM_SPECS, SCHEMA_HASH
from hilstation.protocol.paramspec import schema_hash


@cache
def ancestor_hashes() -> frozenset[int]:
    """The hashes of every prefix (by id) of this schema, this schema's own included."""
    specs = sorted(PARAM_SPECS, key=lambda s: s.id)
    return frozenset(schema_hash(specs[:n]) for n in range(1, len(specs) + 1))


def extends(record_schema_hash: int) -> bool:
    """True if a record made for this schema hash can be read as made for this schema."""
    return record_schema_hash == SCHEMA_HASH or record_schema_hash in ancestor_hashes()
