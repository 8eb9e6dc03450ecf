"""Alembic's environment: run only programmatically (hilstation.history.store.migrate), on the connection the
caller has opened and holds a transaction on (config.attributes["connection"])."""

from __future__ import annotations

from alembic import context

from hilstation.history.schema import metadata

connection = context.config.attributes["connection"]
context.configure(connection=connection, target_metadata=metadata, render_as_batch=True)
with context.begin_transaction():
    context.run_migrations()
