"""Alembic migrations of the study server's schema (applied at startup by ``migrate.upgrade``)."""
