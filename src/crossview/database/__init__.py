"""The geometric database: one SQLite file per model."""

from .store import FORMAT, SCHEMA_VERSION, ModelDatabase

__all__ = ["FORMAT", "SCHEMA_VERSION", "ModelDatabase"]
