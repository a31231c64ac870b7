"""What the viewer page draws, as plain data read from a model database."""

from __future__ import annotations

import numpy as np

__all__ = ["model_data"]

#: Free-space points drawn per view at most (the maps hold one range per bin).
_FREE_POINTS = 3000


def _r(a, nd=5):
    return np.round(np.asarray(a, np.float64), nd).tolist()


def model_data(db, mesh: bool = True) -> dict:
    """The page's data for the latest model of an open :class:`~crossview.database.ModelDatabase`.

    Returns
    -------
    dict
        ``format`` "crossview-viewer", ``name``, ``units``, ``up`` (drawn up: a parallel
        family's normal, a radial family's axis), ``views`` (count), ``completeness``,
        ``complete``, ``volume`` (null while incomplete), ``history`` (completeness after each
        view), ``planes``: per plane ``origin``, ``u``, ``v`` (its 2-D frame), ``label``,
        ``closed``, ``completeness``, ``curves`` (``closed`` and ``uv``: the curve's plane
        coordinates, flattened) and ``gaps`` (``a``, ``b``: end points in plane coordinates,
        ``length``, ``reasons``); ``sensors`` (``name``, ``position``, ``corners``: the
        field's four corner beams a fifth of the way to the model's centre); ``free`` (per view, sampled
        points where its beams were seen to end: the edge of the space it carved); ``mesh``
        (``vertices`` flattened, ``faces`` flattened, ``watertight``) or null.
    """
    model = db.model()
    heights = getattr(model.planes, "heights", None)
    units = model.units or db.units or ""
    gaps = {}
    for g in model.gaps():
        gaps.setdefault(g.plane, []).append(g)
    planes = []
    for k in range(len(model)):
        p = model.planes[k]
        label = f"plane {k}" + (f" at {float(heights[k]):g} {units}".rstrip() if heights is not None else "")
        planes.append({
            "origin": _r(p.origin), "u": _r(p.u, 9), "v": _r(p.v, 9), "label": label,
            "closed": model.plane_closed(k), "completeness": model.plane_completeness(k),
            "curves": [{"closed": c.closed, "uv": _r(c.points2d.reshape(-1), 4)} for c in model[k]],
            "gaps": [{"a": _r(p.to_2d(g.start), 4), "b": _r(p.to_2d(g.end), 4), "length": g.length,
                      "reasons": list(g.reasons)} for g in gaps.get(k, [])],
        })
    lo, hi = model.bounds if model.num_points else (np.zeros(3), np.ones(3))
    size = float(np.max(np.asarray(hi) - np.asarray(lo))) if model.num_points else 1.0
    sensors = []
    for seq in range(1, db.view_count + 1):
        try:
            view = db.stored_view(seq)
        except Exception:  # (a referenced view whose file is gone: no frustum to draw)
            continue
        d = view.directions("model")
        H, W = d.shape[:2]
        corners = [d[i, j] for i, j in ((0, 0), (0, W - 1), (H - 1, W - 1), (H - 1, 0))]
        o = view.pose.translation
        # a small frustum at the sensor: a fifth of the way to the model's centre
        reach = 0.2 * float(np.linalg.norm(0.5 * (np.asarray(lo) + np.asarray(hi)) - o)) or size
        sensors.append({"name": view.name, "position": _r(o),
                        "corners": [_r(o + float(reach) * c) if np.all(np.isfinite(c)) else _r(o) for c in corners]})
    free = []
    for m in model.free_space:
        ok = np.flatnonzero(m.q.reshape(-1) < 65535)
        if not len(ok):
            continue
        pick = ok[np.linspace(0, len(ok) - 1, min(len(ok), _FREE_POINTS)).astype(int)]
        i, j = np.unravel_index(pick, m.q.shape)
        gu = m.lo[0] + (i + 0.5) * m.step[0]
        gv = m.lo[1] + (j + 0.5) * m.step[1]
        d = m.axes[2][None, :] + gu[:, None] * m.axes[0][None, :] + gv[:, None] * m.axes[1][None, :]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        r = m.r0 + m.q.reshape(-1)[pick] * m.scale
        free.append(_r((m.origin[None, :] + r[:, None] * d).reshape(-1), 3))
    mesh_data = None
    if mesh and model.num_points and hasattr(model.planes, "heights"):
        try:
            tm = model.to_mesh(open=not model.complete)
            mesh_data = {"vertices": _r(tm.vertices.reshape(-1), 4), "faces": tm.faces.reshape(-1).tolist(),
                         "watertight": bool(tm.is_watertight)}
        except Exception:  # (a model the mesher cannot take: the page simply has no mesh)
            mesh_data = None
    up = getattr(model.planes, "normal", None)
    up = getattr(model.planes, "axis", None) if up is None else up
    return {"format": "crossview-viewer", "version": 1, "name": db.path.name, "units": units,
            "up": _r(up if up is not None else [0.0, 0.0, 1.0], 9),
            "views": db.view_count, "completeness": model.completeness, "complete": model.complete,
            "volume": model.volume, "history": [h["completeness"] for h in db.history()],
            "bounds": [_r(lo), _r(hi)], "planes": planes, "sensors": sensors, "free": free, "mesh": mesh_data}
