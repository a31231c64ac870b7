"""What no view has seen empty on a plane: where unseen material can still be.

A view that measured a surface at range r along a beam saw that beam empty up to r
(:mod:`crossview.model.carving`). On a cross-section plane, the points no fused view saw
through are the object's own material, the space hidden behind it from every view, and
whatever lies outside every view's field: a bound on where an open plane's missing
contour can run, and the material a cautious user must assume is there.
"""

from __future__ import annotations

import numpy as np
import shapely

from ..errors import InputError

__all__ = ["unseen_region"]


def unseen_region(model, plane: int, bounds, cell: float, tolerance: float | None = None):
    """The part of a plane's rectangle that no fused view has seen empty.

    Parameters
    ----------
    model : CrossSectionModel
    plane : int
        Plane index.
    bounds : (2, 2) float, model units
        ``[[u0, v0], [u1, v1]]``: the rectangle examined, in the plane's coordinates.
    cell : float, model units
        Sampling step: the rectangle is tested at the centres of square cells this wide.
    tolerance : float, optional, model units
        A point counts as seen empty when some view's beam through it measured a surface
        more than this beyond it (default: ``cell``).

    Returns
    -------
    shapely.MultiPolygon
        Plane coordinates: the union of the cells whose centres no view saw through, grown
        by half a cell (so it holds every point within one cell, in u and in v, of an
        unseen centre: the space between a seen and an unseen sample counts as unseen).

    Notes
    -----
    Conservative by construction: the free-space maps round every range towards the sensor
    and take the nearest range over neighbouring beams, so a point is called empty only
    where a view measured past it. A model with no free-space maps (fused from views whose
    beams spread too wide for one map, or from a state saved before the maps) has seen
    nothing empty: the whole rectangle is returned.
    """
    b = np.asarray(bounds, float)
    if b.shape != (2, 2) or not np.all(np.isfinite(b)) or np.any(b[1] <= b[0]):
        raise InputError(f"unseen_region: bounds must be [[u0, v0], [u1, v1]] with u1 > u0 and v1 > v0, "
                         f"got {np.asarray(bounds).tolist()}")
    if not (np.isfinite(cell) and cell > 0):
        raise InputError(f"unseen_region: cell must be a positive length, got {cell!r}")
    if not 0 <= plane < len(model.planes):
        raise InputError(f"unseen_region: plane {plane} out of range (the model has {len(model.planes)})")
    tol = float(cell if tolerance is None else tolerance)
    n = np.maximum(np.ceil((b[1] - b[0]) / cell).astype(int), 1)
    us = b[0, 0] + (np.arange(n[0]) + 0.5) * cell
    vs = b[0, 1] + (np.arange(n[1]) + 0.5) * cell
    U, V = np.meshgrid(us, vs, indexing="ij")
    pts = model.planes[plane].to_3d(np.column_stack([U.ravel(), V.ravel()]))
    seen = np.zeros(len(pts), bool)
    for m in model.free_space:
        m.mark_seen(pts, tol, seen)
    unseen = ~seen.reshape(U.shape)
    return _cells_region(unseen, b[0], cell)


def _cells_region(mask: np.ndarray, corner: np.ndarray, cell: float):
    """The union of a boolean grid's true cells (rows along u), grown by half a cell."""
    boxes = []
    # runs along v in each u column: one rectangle per run, not per cell
    padded = np.pad(mask, ((0, 0), (1, 1)))
    d = np.diff(padded.astype(np.int8), axis=1)
    for i in range(mask.shape[0]):
        starts = np.flatnonzero(d[i] == 1)
        ends = np.flatnonzero(d[i] == -1)
        for s, e in zip(starts, ends):
            boxes.append((corner[0] + i * cell, corner[1] + s * cell, corner[0] + (i + 1) * cell,
                          corner[1] + e * cell))
    if not boxes:
        return shapely.MultiPolygon()
    B = np.asarray(boxes)
    region = shapely.union_all(shapely.box(B[:, 0], B[:, 1], B[:, 2], B[:, 3]))
    grown = region.buffer(cell / 2, quad_segs=2, join_style="mitre")
    parts = [p for p in shapely.get_parts(grown) if p.geom_type == "Polygon"]
    return shapely.MultiPolygon(parts)
