"""Writing files whole or not at all."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import FileFormatError

__all__ = ["atomic_write", "write_trimesh"]

_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write(path, write) -> None:
    """Call ``write(fh)`` on a temporary file in the same folder, then rename it to ``path``.

    A failed or interrupted write never leaves half a file (nor a changed one) at ``path``.
    """
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise FileFormatError(f"{path}: folder {path.parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give what open() would
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


MESH_TYPES = (".stl", ".ply", ".obj")


def write_trimesh(geometry, path, file_type: str | None = None) -> None:
    """Export a trimesh mesh or point cloud whole or not at all.

    The file type is ``file_type`` when given, else the suffix (one of MESH_TYPES).
    """
    path = Path(path)
    if file_type is None:
        ext = path.suffix.lower()
        if ext not in MESH_TYPES:
            raise FileFormatError(f"{path}: file type {ext!r} is not one of {', '.join(MESH_TYPES)}")
        file_type = ext[1:]
    data = geometry.export(file_type=file_type)
    atomic_write(path, lambda fh: fh.write(data if isinstance(data, bytes) else data.encode()))
