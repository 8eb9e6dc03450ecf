"""The board history: a database (SQLite by default, PostgreSQL for a lab) of boards and everything done to them.

An edge (database I/O): the pure core never imports it. The files (captures, records, push logs) stay the source
of truth; the database is rebuilt from them with `History.rebuild` (docs/history.md).

The API: hilstation.history.store (open_history, History and its writers, redacted) and hilstation.history.queries
(what `boards` and `timeline` return). This package's own module loads nothing, so that `hilstation boards --help`
starts without SQLAlchemy.
"""

# a board whose last calibration is older than this many days is flagged "stale" (`--stale DAYS` overrides)
DEFAULT_STALE_DAYS = 90.0
