"""Boolean operations on solids (manifold3d's batch Boolean: one pass for many operands)."""

from __future__ import annotations

import manifold3d as mf

from ..errors import InputError
from .solid import Solid

__all__ = ["union", "difference", "intersection"]


def _boolean(solids, op, what: str) -> Solid:
    solids = list(solids)
    if len(solids) < 2:
        raise InputError(f"{what}: needs at least two operands, got {len(solids)}")
    for s in solids:
        if not isinstance(s, Solid):
            raise InputError(f"{what}: operands must be Solids, got {type(s).__name__}")
    return Solid(mf.Manifold.batch_boolean([s.manifold for s in solids], op))


def union(solids) -> Solid:
    """Boolean OR of two or more solids.

    Examples
    --------
    >>> import crossview as cv
    >>> a, b = cv.box([0, 0, 0], [2, 2, 2]), cv.box([1, 0, 0], [2, 2, 2])
    >>> cv.union([a, b]).volume  # (8 + 8 - 4)
    12.0
    """
    return _boolean(solids, mf.OpType.Add, "union")


def difference(solids) -> Solid:
    """The first solid minus all the others.

    Examples
    --------
    >>> import crossview as cv
    >>> a, b = cv.box([0, 0, 0], [2, 2, 2]), cv.box([1, 0, 0], [2, 2, 2])
    >>> cv.difference([a, b]).volume  # a less b
    4.0
    """
    return _boolean(solids, mf.OpType.Subtract, "difference")


def intersection(solids) -> Solid:
    """Boolean AND of two or more solids.

    Examples
    --------
    >>> import crossview as cv
    >>> a, b = cv.box([0, 0, 0], [2, 2, 2]), cv.box([1, 0, 0], [2, 2, 2])
    >>> cv.intersection([a, b]).volume
    4.0
    """
    return _boolean(solids, mf.OpType.Intersect, "intersection")
