"""``cv.inspect``: a cross-section model against its design (CAD) model."""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import shapely

from ..errors import InputError
from ..solids import Solid, mesh as read_mesh
from .features import design_features, measure_features
from .moments import model_moments, solid_moments
from .register import Registration, register
from .surface import SurfaceIndex

__all__ = ["Inspection", "inspect", "load_design"]

SCALES = ("free", "fixed")
PLANES_FROM = ("model", "cad")


class Inspection(NamedTuple):
    """What :func:`inspect` finds (see docs/inspection.md; :func:`report_document` makes the
    JSON of it)."""

    registration: Registration  # transform: design -> model frame
    tolerance: float
    units: str
    points: np.ndarray  # (N, 3) model frame, units: the points compared
    plane_of: np.ndarray  # (N,) int: their plane
    deviation: np.ndarray  # (N,) signed, units: positive = material outside the design
    planes: list  # per plane: a dict (docs/inspection.md)
    scale_mode: str
    planes_from: str
    design: str  # where the design came from


def load_design(cad) -> tuple[Solid, str]:
    """(solid, description) from a Solid, a mesh file crossview reads (STL, OBJ, PLY, OFF,
    glTF, GLB) or a scene file (.toml: the union of its objects)."""
    if isinstance(cad, Solid):
        return cad, "solid"
    p = Path(cad)
    if p.suffix.lower() == ".toml":
        from ..scene import load_scene

        return load_scene(p).solid, str(p)
    return read_mesh(p, name="cad"), str(p)


def inspect(model, cad, scale: str = "free", tolerance: float = 0.1, planes_from: str = "model") -> Inspection:
    """Register a model's contours to a design and measure how the part deviates from it.

    Parameters
    ----------
    model : CrossSectionModel
        A parallel-plane model, complete or not (its gaps are unseen, not deviations).
    cad : Solid, path
        The design: a closed mesh file or a scene file's solid, in any pose and (with
        ``scale="free"``) at any scale between 0.5x and 2x of the part.
    scale : {"free", "fixed"}
    tolerance : float, units
        A point deviating by more than this is out of tolerance.
    planes_from : {"model", "cad"}
        Compare on the model's planes (the design cut there), or on planes of the design's own
        z axis, as many and as far apart as the model's (the model's mesh cut there).

    Returns
    -------
    Inspection

    Notes
    -----
    The transform maps the design into the model's frame, ``x = s R x_design + t``. Deviation
    is the signed distance from each point to the registered design's surface, positive
    outside. See docs/inspection.md for the registration and every figure's definition.

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> part = cv.box([0, 0, 10], [40, 30, 20])
    >>> eyes = [cv.Sensor(f"v{k}", cv.SphericalDevice(128, 128, (-15, 15), (-15, 15)),
    ...                   cv.Pose(cv.look_at_rotation(p, [0, 0, 10], [0, 0, 1]), p))
    ...         for k, p in enumerate([[150, 40, 60], [-150, -40, 60], [40, -150, 60], [-40, 150, 60]])]
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:1:19:1"))
    >>> for v in cv.Scene([("part", part)], eyes).scan():
    ...     _ = model.update(v)
    >>> turn = cv.rotation_matrix({"axis": [0, 0, 1], "angle": 90})
    >>> design = part.scaled(0.5).rotated(turn).translated([5, 0, 0])  # the design: elsewhere, half the size
    >>> ins = cv.inspect(model, design, tolerance=0.5)
    >>> round(ins.registration.transform.scale, 4)  # the part is twice the design
    2.0
    >>> bool(np.abs(ins.deviation).max() < 0.5)
    True
    """
    if scale not in SCALES:
        raise InputError(f"scale: {scale!r} is not one of {', '.join(SCALES)}")
    if planes_from not in PLANES_FROM:
        raise InputError(f"planes_from: {planes_from!r} is not one of {', '.join(PLANES_FROM)}")
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) or not (math.isfinite(tolerance)
                                                                                  and tolerance > 0):
        raise InputError(f"tolerance: must be a positive number, got {tolerance!r}")
    solid, where = load_design(cad)
    planes = model.planes
    if not hasattr(planes, "heights"):
        raise InputError("inspect: the model's planes must be a parallel family")
    per_plane = [np.vstack([c.points for c in model[k]]) if len(model[k]) else np.zeros((0, 3))
                 for k in range(len(planes))]
    P = np.vstack(per_plane)
    if len(P) < 20:
        raise InputError(f"inspect: the model holds {len(P)} contour points; nothing to register")
    try:
        mm = model_moments(model)
    except InputError:
        mm = None  # (no enclosed area anywhere: the points' spread starts the search)
    surface = SurfaceIndex(solid)
    reg = register(P, surface, mm, solid_moments(solid), scale=scale)
    T = reg.transform
    design = solid.transformed(T.matrix())
    if planes_from == "model":
        plane_list, pts = list(planes), per_plane
        model_sections = [[c.points2d for c in model[k]] for k in range(len(planes))]
        closed = [model.plane_closed(k) for k in range(len(planes))]
        areas = [model.area(k) for k in range(len(planes))]
        perims = [sum(c.length for c in model[k]) for k in range(len(planes))]
    else:
        plane_list, pts, model_sections, closed, areas, perims = _cad_planes(model, T, solid)
    Ti = T.inverse()
    plane_of = np.concatenate([np.full(len(p), k) for k, p in enumerate(pts)]).astype(np.int64)
    Pall = np.vstack(pts) if len(plane_of) else np.zeros((0, 3))
    _, d, _ = surface.closest(Ti.apply(Pall))
    dev = d * T.scale
    size = float(np.linalg.norm(np.ptp(Pall, axis=0))) if len(Pall) else 1.0
    cover = max(3 * tolerance, 0.005 * size)
    rows = []
    for k, pl in enumerate(plane_list):
        rows.append(_plane_row(k, pl, design, pts[k], dev[plane_of == k], model_sections[k], closed[k], areas[k],
                               perims[k], tolerance, cover))
    return Inspection(reg, float(tolerance), getattr(model, "units", None) or "", Pall, plane_of, dev, rows,
                      scale, planes_from, where)


def _plane_row(k, pl, design, P, dev, curves2d, closed, area, perim, tol, cover):
    sec = design.section(pl)
    rings = [np.asarray(p.exterior.coords) for p in sec.geoms] + [np.asarray(i.coords) for p in sec.geoms
                                                                for i in p.interiors]
    cad_area = float(sec.area)
    cad_perim = float(sec.length)
    row = {"index": k, "position": float(np.asarray(pl.origin) @ np.asarray(pl.normal)), "points": int(len(P)),
           "closed": bool(closed), "model_area": area, "cad_area": cad_area,
           "area_difference": None if area is None else float(area - cad_area),
           "model_perimeter": float(perim), "cad_perimeter": cad_perim,
           "perimeter_difference": float(perim - cad_perim) if closed else None,
           "max_deviation": float(np.max(np.abs(dev))) if len(dev) else None,
           "rms_deviation": float(np.sqrt(np.mean(dev ** 2))) if len(dev) else None,
           "out_of_tolerance": int(np.sum(np.abs(dev) > tol))}
    # the design's section length no measured curve passes near: unseen, not deviating
    unseen = 0.0
    if cad_perim > 0:
        lines = shapely.MultiLineString(rings)
        step = max(cover / 4, cad_perim / 4000)
        samples = shapely.line_interpolate_point(lines, np.arange(0, lines.length, step))
        lines2d = [np.vstack([c, c[:1]]) for c in curves2d if len(c) >= 2]
        if lines2d:
            far = shapely.distance(samples, shapely.MultiLineString(lines2d)) > cover
        elif len(P):  # measured as points (contours crossing the plane)
            far = shapely.distance(samples, shapely.MultiPoint(pl.to_2d(P))) > cover
        else:
            far = np.ones(len(samples), bool)
        unseen = float(np.mean(far) * cad_perim)
    row["unseen_length"] = unseen
    if cad_perim == 0 and len(P) == 0:
        row["status"] = "empty"
    elif len(P) == 0:
        row["status"] = "unseen"
    elif row["out_of_tolerance"]:
        row["status"] = "fail"
    else:
        row["status"] = "pass" if unseen == 0 else "pass, partly unseen"
    feats = design_features(rings, min_line=max(4 * cover, 0.05 * cad_perim / max(len(rings), 1)))
    P2 = pl.to_2d(P) if len(P) else np.zeros((0, 2))
    fits = measure_features(feats, P2, cover)
    row["features"] = [_feature_row(pl, f, m) for f, m in zip(feats, fits)]
    return row


def _feature_row(pl, f, m):
    to3 = lambda q: [float(v) for v in pl.to_3d(np.asarray(q, float)[None])[0]]  # noqa: E731
    if f["kind"] == "circle":
        out = {"kind": "circle", "full": f["full"], "design": {"centre": to3(f["centre"]),
                                                             "diameter": 2 * f["radius"]}}
        if m is not None:
            out["measured"] = {"centre": to3(m["centre"]), "diameter": 2 * m["radius"], "rms": m["rms"],
                               "points": m["points"]}
            out["difference"] = {"centre": float(np.linalg.norm(np.asarray(m["centre"]) - f["centre"])),
                                 "diameter": 2 * (m["radius"] - f["radius"])}
        return out
    d3 = lambda v: [float(x) for x in (pl.to_3d(np.asarray(v)[None])[0] - pl.to_3d(np.zeros((1, 2)))[0])]  # noqa
    out = {"kind": "line", "design": {"point": to3(f["point"]), "direction": d3(f["direction"]),
                                      "length": f["length"]}}
    if m is not None:
        ang = math.degrees(math.atan2(abs(f["direction"][0] * m["direction"][1] - f["direction"][1] * m["direction"][0]),
                                      float(f["direction"] @ m["direction"])))
        out["measured"] = {"point": to3(m["point"]), "direction": d3(m["direction"]),
                           "straightness": m["straightness"], "points": m["points"]}
        out["difference"] = {"angle_deg": ang}
    return out


def _cad_planes(model, T, solid):
    """Planes along the design's own z axis (in the model's frame), spaced as the model's,
    spanning the design. The measured sections: the model's mesh cut there (areas and
    perimeters too); where the model cannot be meshed, the points where its contours cross
    each plane (no area, no perimeter)."""
    from ..errors import GeometryError
    from ..sections.planes import ParallelPlanes

    h = np.asarray(model.planes.heights, float)
    step = float(np.median(np.abs(np.diff(h)))) if len(h) > 1 else 1.0
    n = T.rotation[:, 2]
    lo, hi = solid.bounds
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    s = T.apply(corners) @ n
    heights = np.arange(float(s.min()) + step / 2, float(s.max()), step)
    family = ParallelPlanes(n, heights)
    try:
        mesh = model.to_mesh(open=not model.complete)
    except GeometryError:
        mesh = None
    if mesh is None:
        pts = _crossings(model, n, heights)
        return (list(family), pts, [[] for _ in heights], [False] * len(heights), [None] * len(heights),
                [0.0] * len(heights))
    pts, secs, closed, areas, perims = [], [], [], [], []
    for pl in family:
        sec = mesh.section(plane_origin=pl.origin, plane_normal=pl.normal)
        if sec is None:
            pts.append(np.zeros((0, 3)))
            secs.append([])
            closed.append(False)
            areas.append(None)
            perims.append(0.0)
            continue
        loops = [sec.vertices[e.points] for e in sec.entities]
        pts.append(np.vstack(loops))
        secs.append([pl.to_2d(q) for q in loops])
        ok = all(e.closed for e in sec.entities)
        closed.append(ok)
        poly = None
        if ok:  # nested loops: holes by symmetric difference
            for q in loops:
                if len(q) >= 3:
                    g = shapely.Polygon(pl.to_2d(q)).buffer(0)
                    poly = g if poly is None else shapely.symmetric_difference(poly, g)
        areas.append(float(poly.area) if poly is not None else None)
        perims.append(float(sum(np.linalg.norm(np.diff(q, axis=0), axis=1).sum() for q in loops)))
    return list(family), pts, secs, closed, areas, perims


def _crossings(model, n, heights):
    """Per height, the points where the model's contours (polylines) cross the plane
    n . x = height, linearly interpolated."""
    out = [[] for _ in heights]
    for k in range(len(model.planes)):
        for c in model[k]:
            P = np.asarray(c.points, float)
            if c.closed:
                P = np.vstack([P, P[:1]])
            s = P @ n
            a, b = s[:-1], s[1:]
            lo = np.searchsorted(heights, np.minimum(a, b), side="left")
            hi = np.searchsorted(heights, np.maximum(a, b), side="left")
            cnt = hi - lo
            seg = np.repeat(np.arange(len(a)), cnt)
            if not len(seg):
                continue
            first = np.repeat(lo, cnt)
            offs = np.arange(len(seg)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
            j = first + offs
            t = (heights[j] - a[seg]) / (b[seg] - a[seg])
            q = P[seg] + t[:, None] * (P[seg + 1] - P[seg])
            for jj in np.unique(j):
                out[jj].append(q[j == jj])
    return [np.vstack(o) if o else np.zeros((0, 3)) for o in out]
