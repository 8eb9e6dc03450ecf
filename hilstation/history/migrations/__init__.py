"""Alembic's migrations of the history's schema, run by open_history (upgrade to head)."""
