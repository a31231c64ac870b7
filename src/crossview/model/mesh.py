"""A triangle mesh through a model's contours: tiling between adjacent planes, branching, caps."""

from __future__ import annotations

import numpy as np

from ..errors import InputError, ModelIncompleteError
from ..sections.planes import ParallelPlanes
from . import _tiling

__all__ = ["contours_to_mesh"]


def contours_to_mesh(model, open: bool = False):
    """The surface through a model's contours, its vertices the contour points themselves.

    Parameters
    ----------
    model : CrossSectionModel
        A model on a parallel plane family; complete unless ``open``.
    open : bool, optional
        Mesh what was seen of an incomplete model: closed loops as for a complete model, open
        curves tiled to the nearby curves of the adjacent planes, the gaps left as the
        mesh's boundaries. The result is not watertight.

    Returns
    -------
    trimesh.Trimesh
        Model units, modeling frame; outward normals. Watertight (when not ``open``) with no
        degenerate triangles; about two triangles per contour point (each point is a vertex
        of the bands above and below its plane) plus the caps.

    Notes
    -----
    Between two adjacent planes the loops are paired by the overlap of the regions they
    bound (a loop's own face: its polygon less the loops directly inside it), outer loops
    with outer loops and holes with holes. A pair of loops is tiled by merging their
    parameters, a triangle per vertex of either (the lower loop's vertices at their
    nearest points on the upper loop, so that edges and corners sampled differently
    match). Where a loop splits or loops merge (branching), the loops of each side are
    first joined into one sequence by bridges through a vertex between the planes
    (Christiansen and Sederberg, 1978). A loop without a partner on one side is capped
    there by a flat face on its own plane (GEOS's constrained Delaunay triangulation onto
    the loop's own points), with the loops nested in it as its holes. The mesh's
    cross-section on each plane is that plane's contours exactly; between the planes it
    interpolates linearly (docs/model.md).
    """
    import trimesh

    if not isinstance(model.planes, ParallelPlanes):
        raise InputError("to_mesh: needs a parallel plane family")
    if not open and not model.complete:
        raise ModelIncompleteError(f"to_mesh: the model is incomplete ({model.closed_planes} of {len(model)} planes "
                         "closed; open=True meshes what was seen)")
    family = model.planes
    order = np.argsort(family.heights)
    stack = _tiling.Stack(family, order)
    for k in order:
        for c in model[k]:
            if c.closed or open:
                stack.add(int(k), c.points2d, c.closed)
    faces = stack.faces(open_curves=open, closed_planes=[model.plane_closed(int(k)) for k in order])
    mesh = trimesh.Trimesh(stack.vertices, faces, process=False)
    mesh.remove_unreferenced_vertices()  # (the bridge vertices of a branching that fell back)
    return mesh
