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
    """Base class of every error crossview raises on purpose.

    Examples
    --------
    >>> import crossview as cv
    >>> try:
    ...     cv.parse_planes("w:0:1:0.1")
    ... except cv.CrossviewError as exc:  # every error crossview raises on purpose
    ...     print(type(exc).__name__)
    InputError
    """


class InputError(CrossviewError, ValueError):
    """A value given by the caller is invalid (wrong shape, range, type or option).

    Examples
    --------
    >>> import crossview as cv
    >>> try:
    ...     cv.sphere([0, 0, 0], -1.0)
    ... except cv.InputError as exc:
    ...     print(exc)
    sphere.radius: must be positive and finite, got -1.0
    """


class SceneError(InputError):
    """A scene description (TOML file or dict) is invalid; the message names the key.

    Examples
    --------
    >>> import os, tempfile, crossview as cv
    >>> path = os.path.join(tempfile.mkdtemp(), "bad.toml")
    >>> _ = open(path, "w").write('[[object]]\\nname = "b"\\nshape = "blob"\\n')
    >>> try:
    ...     cv.load_scene(path)
    ... except cv.SceneError as exc:  # the message names the key
    ...     print("object" in str(exc) and "shape" in str(exc))
    True
    """


class ModelIncompleteError(InputError):
    """What was asked needs a complete model (every plane closed) and this one is not: a
    watertight mesh, say. The CLI exits with status 3 for it.

    Examples
    --------
    >>> import crossview as cv
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:0:10:5"))
    >>> try:
    ...     model.to_mesh()
    ... except cv.ModelIncompleteError as exc:
    ...     print(str(exc).split(" (")[0])
    to_mesh: the model is incomplete
    """


class FileFormatError(CrossviewError, OSError):
    """A file is missing, unreadable, truncated or not of the expected format.

    Examples
    --------
    >>> import crossview as cv
    >>> try:
    ...     cv.load_view("no-such-view.npz")
    ... except cv.FileFormatError as exc:
    ...     print(exc)
    no-such-view.npz: range-image file not found
    """


class GeometryError(CrossviewError):
    """A geometric construction failed (non-manifold mesh, empty Boolean result, ...).

    Examples
    --------
    >>> import crossview as cv
    >>> issubclass(cv.GeometryError, cv.CrossviewError)
    True
    """
