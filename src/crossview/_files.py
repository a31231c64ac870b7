"""Writing files whole or not at all, never over an input, never outside the output folder."""

from __future__ import annotations

import errno
import os
import re
import tempfile
import tomllib
from pathlib import Path

from .errors import FileFormatError, InputError

__all__ = ["atomic_write", "check_output", "check_outputs", "output_name", "unique_names",
           "os_error", "Outputs"]

_UMASK = os.umask(0)
os.umask(_UMASK)


def os_error(path, exc: OSError, doing: str = "cannot write") -> FileFormatError:
    """A one-line error for an operating-system failure on ``path`` (full disk, read-only
    folder, permission, a folder where a file was expected)."""
    cause = exc.strerror or str(exc)
    if exc.errno == errno.ENOSPC:
        cause = "no space left on the device"
    return FileFormatError(f"{path}: {doing} ({cause})")


def check_output(path, inputs=(), kind: str = "file") -> Path:
    """``path`` as an output: refused when it is an existing folder, lies in a missing folder,
    or is the same file as one of ``inputs`` (compared by device and inode, whatever the names)."""
    p = Path(path)
    if kind == "file":
        if p.is_dir():
            raise FileFormatError(f"{p}: is a folder, not a file to write")
        parent = p.parent if str(p.parent) else Path(".")
        if not parent.is_dir():
            raise FileFormatError(f"{p}: folder {parent} does not exist")
    if p.exists():
        for q in inputs:
            try:
                same = os.path.samefile(p, q)
            except OSError:
                continue
            if same:
                raise FileFormatError(f"{p}: is the input {q}; refusing to overwrite it")
    return p


def check_outputs(paths, inputs) -> None:
    """:func:`check_output` for each of ``paths`` (None entries skipped), and no two the same file."""
    seen = []
    for p in paths:
        if p is None:
            continue
        check_output(p, inputs)
        for q in seen:
            if Path(p).resolve() == Path(q).resolve():
                raise FileFormatError(f"{p}: given as two outputs")
        seen.append(p)


_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


def output_name(name: str, what: str = "name") -> str:
    """A file-name stem made from a name that comes from an input (a sensor's name, a scan's):
    path separators, parent references and other characters outside ``A-Z a-z 0-9 . _ + -``
    become ``_`` (one for a run), leading and trailing dots and ``_`` go, so the file it names
    stays inside the output folder and is not hidden."""
    stem = _UNSAFE.sub("_", str(name)).replace("..", "_")
    stem = re.sub("_+", "_", stem).strip("._") or "view"
    return stem[:120]


def unique_names(names) -> list[str]:
    """Output stems for ``names``, made safe (:func:`output_name`) and distinct: a repeated
    stem gets ``-2``, ``-3``, ... in input order (case-insensitively, for file systems that fold case)."""
    out, used = [], set()
    for n in names:
        stem = output_name(n)
        cand, k = stem, 2
        while cand.lower() in used:
            cand = f"{stem}-{k}"
            k += 1
        used.add(cand.lower())
        out.append(cand)
    return out


class Outputs:
    """The files one command writes, whole or not at all as a set: when the command fails
    half way (a full disk at the third view), the files it had written are removed again, and
    the output folder too if it made it and left it empty.

    ``with Outputs() as out: d = out.folder(DIR); out.write(d / "a.npz", view.save)``. A file
    that was there before the command is replaced only whole (atomic writes), and never
    removed.
    """

    def __init__(self):
        self._files: list[Path] = []
        self._made: list[Path] = []

    def folder(self, path) -> Path:
        d = Path(path)
        if d.exists() and not d.is_dir():
            raise FileFormatError(f"{d}: exists and is not a folder")
        missing = []
        q = d
        while not q.exists():
            missing.append(q)
            q = q.parent
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise os_error(d, exc, "cannot create folder") from None
        self._made.extend(missing)  # deepest first
        return d

    def write(self, path, write) -> None:
        """Call ``write(path)``; remember ``path`` for removal if the command fails later and
        the file is new."""
        p = Path(path)
        existed = p.exists()
        write(p)
        if not existed:
            self._files.append(p)

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is None:
            return False
        for f in self._files:
            _unlink(f)
        for d in self._made:
            try:
                d.rmdir()
            except OSError:
                break
        return False


def atomic_write(path, write) -> None:
    """Call ``write(fh)`` on a temporary file in the same folder, then rename it to ``path``.

    A failed or interrupted write never leaves half a file (nor a changed one) at ``path``;
    an operating-system failure (full disk, read-only folder) is one line naming the file.
    """
    path = check_output(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise os_error(path, exc) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give what open() would
        os.replace(tmp, path)
    except OSError as exc:
        _unlink(tmp)
        if isinstance(exc, FileFormatError):
            raise
        raise os_error(path, exc) from None
    except BaseException:
        _unlink(tmp)
        raise


def _unlink(tmp) -> None:
    try:
        os.unlink(tmp)
    except OSError:
        pass




def read_toml(path, kind: str, error=InputError) -> dict:
    """The table of a TOML file of ``kind`` ("scene file", ...), or one line naming the file:
    not found, not UTF-8, not TOML (``error``), nested too deeply (``error``), unreadable."""
    p = Path(path)
    if not p.is_file():
        raise FileFormatError(f"{p}: {kind} not found")
    try:
        with open(p, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{p}: not valid TOML ({exc})") from None
    except RecursionError:
        raise error(f"{p}: not a {kind} (TOML nested too deeply)") from None
    except UnicodeDecodeError:
        raise FileFormatError(f"{p}: not a {kind} (not UTF-8 text)") from None
    except OSError as exc:
        raise FileFormatError(f"{p}: cannot read ({exc.strerror or exc})") from None
