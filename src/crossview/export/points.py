"""The model's contour points with what the model knows of each: PLY, XYZ, CSV, LAS and LAZ."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ._kinds import file_type

__all__ = ["POINT_TYPES", "model_points", "write_points"]

#: extension -> what it is
POINT_TYPES = {".ply": "binary PLY, float64 x y z with sigma, weight, plane",
               ".xyz": "text, x y z per line", ".csv": "text with a header: x,y,z,sigma,weight,plane",
               ".las": "ASPRS LAS 1.4 (laspy), sigma, weight and plane as extra bytes",
               ".laz": "compressed LAS (laspy with lazrs)"}


def model_points(model) -> np.ndarray:
    """Every contour point of the model as one structured array.

    Returns
    -------
    (N,) structured array
        ``x``, ``y``, ``z`` float64, model units, modeling frame; ``sigma`` float32, model
        units (the point's position uncertainty along the plane); ``weight`` float32 (the
        information fused into it); ``plane`` int32 (its plane's index). Plane by plane, curve
        by curve, in contour order.

    Examples
    --------
    >>> import crossview as cv
    >>> pts = cv.model_points(cv.CrossSectionModel(cv.parse_planes("z:0:10:5")))
    >>> pts.dtype.names, len(pts)
    (('x', 'y', 'z', 'sigma', 'weight', 'plane'), 0)
    """
    t = model.table()
    out = np.zeros(t.num_points, dtype=[("x", "<f8"), ("y", "<f8"), ("z", "<f8"), ("sigma", "<f4"),
                                         ("weight", "<f4"), ("plane", "<i4")])
    plane = np.repeat(t.plane, t.sizes)
    xyz = np.empty((t.num_points, 3))
    for k in np.unique(plane):
        sel = plane == k
        xyz[sel] = model.planes[int(k)].to_3d(t.points2d[sel])
    out["x"], out["y"], out["z"] = xyz.T
    out["sigma"] = t.columns["sigma"]
    out["weight"] = t.columns["weight"]
    out["plane"] = plane
    return out


def write_points(model, path) -> Path:
    """Write the model's contour points (:func:`model_points`) as the extension says.

    Parameters
    ----------
    model : CrossSectionModel
    path : str or Path
        ``.ply``, ``.xyz``, ``.csv``, ``.las`` or ``.laz``; written whole or not at all.

    Returns
    -------
    Path

    Notes
    -----
    Coordinates are float64 in the model's units (PLY, text) so that georeferenced
    coordinates keep their precision. LAS stores integers: the offset is the points' lower
    corner and the scale the power of ten that keeps 1e8 steps across the points' extent
    (at least a thousandth of the smallest sigma), so nothing is lost that the model knows;
    LAS has no unit field without a coordinate system, so its numbers are the model's units.

    Examples
    --------
    >>> import os, tempfile, crossview as cv
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:0:10:5"))
    >>> cv.write_points(model, os.path.join(tempfile.mkdtemp(), "p.laz")).name
    'p.laz'
    """
    ext = file_type(path, POINT_TYPES, "points")
    pts = model_points(model)
    if ext == ".ply":
        header = ("ply\nformat binary_little_endian 1.0\ncomment crossview contour points, units "
                  f"{model.units or 'unknown'}\nelement vertex {len(pts)}\nproperty double x\nproperty double y\n"
                  "property double z\nproperty float sigma\nproperty float weight\nproperty int plane\nend_header\n")
        blob = header.encode() + pts.tobytes()
    elif ext == ".xyz":
        blob = "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in zip(*(pts[n].tolist() for n in "xyz"))).encode()
    elif ext == ".csv":
        rows = zip(*(pts[n].tolist() for n in pts.dtype.names))
        # float64 by repr (the shortest text that reads back to the same number), float32 in 9 digits
        blob = ("x,y,z,sigma,weight,plane\n" + "".join(f"{x!r},{y!r},{z!r},{s:.9g},{w:.9g},{k}\n"
                                                      for x, y, z, s, w, k in rows)).encode()
    else:
        blob = _las(pts, compress=ext == ".laz")
    atomic_write(Path(path), lambda fh: fh.write(blob))
    return Path(path)


def _las(pts, compress: bool) -> bytes:
    import laspy

    header = laspy.LasHeader(point_format=6, version="1.4")
    header.add_extra_dims([laspy.ExtraBytesParams("sigma", np.float32, description="position sigma"),
                           laspy.ExtraBytesParams("weight", np.float32, description="fused information"),
                           laspy.ExtraBytesParams("plane", np.int32, description="plane index")])
    xyz = np.column_stack([pts["x"], pts["y"], pts["z"]])
    lo = xyz.min(axis=0) if len(xyz) else np.zeros(3)
    extent = float(np.ptp(xyz, axis=0).max()) if len(xyz) else 0.0
    header.offsets = lo
    header.scales = np.full(3, _las_scale(extent))
    las = laspy.LasData(header)
    las.x, las.y, las.z = xyz.T
    las.sigma = pts["sigma"]
    las.weight = pts["weight"]
    las.plane = pts["plane"]
    buf = io.BytesIO()
    las.write(buf, do_compress=compress)
    return buf.getvalue()


def _las_scale(extent: float) -> float:
    """The finest power of ten whose int32 steps span ``extent`` from the offset."""
    return float(10.0 ** np.ceil(np.log10(max(extent, 1e-3) / 2.0e9)))
