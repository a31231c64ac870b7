"""The model's contours: JSON (crossview's own), DXF (CAD), SVG (a sheet) and CSV (a table)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ..errors import FileFormatError
from ._kinds import file_type

__all__ = ["CONTOUR_TYPES", "contours_document", "read_contours", "write_contours"]

FORMAT, VERSION = "crossview-contours", 2

#: extension -> what it is
CONTOUR_TYPES = {".json": "crossview-contours JSON (crossview/schemas/contours.schema.json)",
                 ".dxf": "DXF R2010, a layer per plane, 3-D polylines (ezdxf)",
                 ".svg": "a sheet of every plane's curves at one scale, gaps dashed",
                 ".csv": "a row per plane: height, area, perimeter, centroid, closed, gap length"}


def contours_document(model) -> dict:
    """The model's contours as plain data (format "crossview-contours", version 2).

    Returns
    -------
    dict
        ``units``, ``complete``, ``completeness``, ``volume`` (null while incomplete) and
        ``planes``: per plane its ``index``, ``origin``, ``normal``, ``u`` and ``v`` (the plane's
        2-D frame: a point (a, b) is ``origin + a u + b v``), ``area`` (null while open),
        ``complete``, ``completeness``, ``curves`` (``closed``, ``ends``: the two end reasons of
        an open curve, ``points``: modeling-frame points) and ``gaps`` (``start``, ``end``,
        ``length``, ``reasons``). Lengths in the model's units.

    Examples
    --------
    >>> import crossview as cv
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:0:10:5"))
    >>> doc = cv.contours_document(model)
    >>> doc["format"], doc["version"], len(doc["planes"]), doc["planes"][0]["u"]
    ('crossview-contours', 2, 3, [1.0, 0.0, 0.0])
    """
    gaps = {}
    for g in model.gaps():
        gaps.setdefault(g.plane, []).append({k: v for k, v in g.to_dict().items() if k != "plane"})
    planes = []
    for k in range(len(model)):
        p = model.planes[k]
        curves = [{"closed": c.closed, "ends": list(c.end_reasons), "points": c.points.tolist()} for c in model[k]]
        planes.append({"index": k, "origin": p.origin.tolist(), "normal": p.normal.tolist(), "u": p.u.tolist(),
                       "v": p.v.tolist(), "area": model.area(k), "complete": model.plane_closed(k),
                       "completeness": model.plane_completeness(k), "curves": curves, "gaps": gaps.get(k, [])})
    return {"format": FORMAT, "version": VERSION, "units": model.units or "", "complete": model.complete,
            "completeness": model.completeness, "volume": model.volume, "planes": planes}


def read_contours(path) -> dict:
    """Read a contours JSON file (version 2, or version 1 given as version 2).

    Version 1 did not record the planes' ``u``, ``v``, ``completeness`` and ``gaps`` (null
    here) nor the curves' ``ends`` (empty here).

    Examples
    --------
    >>> import os, tempfile, crossview as cv
    >>> path = os.path.join(tempfile.mkdtemp(), "c.json")
    >>> _ = cv.write_contours(cv.CrossSectionModel(cv.parse_planes("z:0:10:5")), path)
    >>> cv.read_contours(path)["version"]
    2
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise FileFormatError(f"{p}: file not found") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FileFormatError(f"{p}: not a JSON file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise FileFormatError(f"{p}: not a crossview contours file (format is not {FORMAT!r})")
    version = doc.get("version")
    if version not in (1, 2):
        raise FileFormatError(f"{p}: contours version {version!r}; this crossview reads versions 1 and 2")
    if version == 1:
        for plane in doc.get("planes", []):
            for key in ("u", "v", "completeness", "gaps"):
                plane.setdefault(key, None)
            for c in plane.get("curves", []):
                c.setdefault("ends", [])
        doc["version"] = 2
    return doc


def write_contours(model, path) -> Path:
    """Write the model's contours as the extension says (:data:`CONTOUR_TYPES`), whole or
    not at all.

    Notes
    -----
    JSON: :func:`contours_document`. DXF: one layer per plane (``PLANE_0000``, ...), each curve a
    3-D polyline (closed when the curve is), drawing units the model's ($INSUNITS), gaps
    as lines on layer ``GAPS``. SVG: one panel per plane in the plane's (u, v) frame (u to
    the right, v up), all at one scale with a scale bar, closed curves blue, open ones
    black, gaps dashed red. CSV: per plane its index, height along the family's normal
    (parallel planes), origin, area (empty while open), perimeter of its curves, centroid
    of its area (u, v and x, y, z; empty while open), whether it is closed, its curves and
    its gaps' total length.

    Examples
    --------
    >>> import os, tempfile, crossview as cv
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:0:10:5"))
    >>> folder = tempfile.mkdtemp()
    >>> [cv.write_contours(model, os.path.join(folder, f"c{ext}")).suffix for ext in (".json", ".dxf", ".svg", ".csv")]
    ['.json', '.dxf', '.svg', '.csv']
    """
    ext = file_type(path, CONTOUR_TYPES, "contours")
    if ext == ".json":
        blob = json.dumps(contours_document(model)).encode()
    elif ext == ".csv":
        blob = _csv(model).encode()
    elif ext == ".dxf":
        blob = _dxf(model)
    else:
        from .sheet import svg_sheet

        blob = svg_sheet(model).encode()
    atomic_write(Path(path), lambda fh: fh.write(blob))
    return Path(path)


def _centroid(loops) -> tuple:
    """Area and centroid of the region bounded by closed loops (holes clockwise)."""
    a = cx = cy = 0.0
    for q in loops:
        x, y = q[:, 0], q[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        a += 0.5 * cross.sum()
        cx += ((x + xn) * cross).sum() / 6.0
        cy += ((y + yn) * cross).sum() / 6.0
    return (a, cx / a, cy / a) if a else (a, np.nan, np.nan)


def _csv(model) -> str:
    normal = getattr(model.planes, "normal", None)
    gap_len = {}
    for g in model.gaps():
        gap_len[g.plane] = gap_len.get(g.plane, 0.0) + g.length
    lines = ["plane,height,origin_x,origin_y,origin_z,area,perimeter,centroid_u,centroid_v,centroid_x,centroid_y,"
             "centroid_z,closed,curves,gap_length"]
    f = lambda v: "" if v is None or not np.isfinite(v) else repr(float(v))
    for k in range(len(model)):
        p = model.planes[k]
        curves = model[k]
        per = sum(c.length for c in curves)
        closed = model.plane_closed(k)
        area = cu = cv_ = None
        cxyz = [None] * 3
        if closed and curves:
            area, cu, cv_ = _centroid([c.points2d for c in curves])
            cxyz = p.to_3d(np.array([cu, cv_])).tolist()
        height = float(np.dot(normal, p.origin)) if normal is not None else None
        lines.append(",".join([str(k), f(height), *map(f, p.origin), f(area), f(per), f(cu), f(cv_), *map(f, cxyz),
                               "true" if closed else "false", str(len(curves)), f(gap_len.get(k, 0.0))]))
    return "\n".join(lines) + "\n"


def _dxf(model) -> bytes:
    import ezdxf
    from ezdxf.units import InsertUnits as U

    doc = ezdxf.new("R2010")
    doc.units = {"mm": U.Millimeters, "m": U.Meters, "cm": U.Centimeters, "in": U.Inches, "um": U.Microns,
                 "ft": U.Feet}.get(model.units or "", U.Unitless)
    msp = doc.modelspace()
    doc.layers.add("GAPS", color=1)
    for k in range(len(model)):
        name = f"PLANE_{k:04d}"
        curves = model[k]
        if not curves:
            continue
        doc.layers.add(name, color=5 if model.plane_closed(k) else 7)
        for c in curves:
            msp.add_polyline3d(c.points.tolist(), close=c.closed, dxfattribs={"layer": name})
    for g in model.gaps():
        msp.add_line(g.start.tolist(), g.end.tolist(), dxfattribs={"layer": "GAPS"})
    buf = io.StringIO()
    doc.write(buf)
    return buf.getvalue().encode("utf-8")
