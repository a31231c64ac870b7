"""The one exception hierarchy of crossview.

Every error that crossview raises on purpose derives from :class:`CrossviewError`,
so a caller can catch the library's errors without catching programming errors.
Messages are one line and name the file, key or value at fault; the CLI prints
them as they are and exits with status 2.
"""

from __future__ import annotations

__all__ = [
    "CrossviewError",
    "InputError",
    "SceneError",
    "FileFormatError",
    "GeometryError",
    "ModelIncompleteError",
]


class CrossviewError(Exception):
    """Base class of every error crossview raises on purpose."""


class InputError(CrossviewError, ValueError):
    """A value given by the caller is invalid (wrong shape, range, type or option)."""


class SceneError(InputError):
    """A scene description (TOML file or dict) is invalid; the message names the key."""


class ModelIncompleteError(InputError):
    """What was asked needs a complete model (every plane closed) and this one is not: a
    watertight mesh, say. The CLI exits with status 3 for it."""


class FileFormatError(CrossviewError, OSError):
    """A file is missing, unreadable, truncated or not of the expected format."""


class GeometryError(CrossviewError):
    """A geometric construction failed (non-manifold mesh, empty Boolean result, ...)."""
