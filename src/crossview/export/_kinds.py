"""The extension of an output file, checked against the types a writer knows."""

from __future__ import annotations

from pathlib import Path

from ..errors import InputError


def file_type(path, types: dict, what: str) -> str:
    """``path``'s extension (lower case, with its dot) when it is one of ``types``; else one
    line naming the file and listing the types (a wrong extension is never written as
    something else)."""
    p = Path(path)
    name = p.name.lower()
    for ext in sorted(types, key=len, reverse=True):  # (.ply before .y, .laz before .z)
        if name.endswith(ext):
            return ext
    raise InputError(f"{p}: {what} cannot be written as {p.suffix or 'a file without extension'!r}; "
                     f"valid: {', '.join(types)}")
