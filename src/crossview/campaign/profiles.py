"""A tunnel's profiles against its design: per station, the measured profile's area, the
overbreak and underbreak (areas outside and inside the design) and the largest deviations.

Profile coordinates as in :mod:`crossview.campaign.tunnel`: (lateral, up) from the axis, in
the model's units.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely

from ..errors import FileFormatError, InputError

__all__ = ["tunnel_profiles"]


def _profile_2d(curve_pts: np.ndarray, origin: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """3-D points of a profile plane to (lateral, up): lateral along z x normal (the
    alignment's left), up along +z, both from the plane's origin on the axis."""
    z = np.array([0.0, 0.0, 1.0])
    left = np.cross(z, normal)
    left /= np.linalg.norm(left)
    rel = curve_pts - origin
    return np.column_stack([rel @ left, rel @ z])


def tunnel_profiles(model, design_profile, stations=None) -> dict:
    """Each plane's measured profile against the design.

    Parameters
    ----------
    model : CrossSectionModel
        On guide planes normal to the alignment (horizontal normals), z up.
    design_profile : (M, 2) float, model units
        The design as a closed polygon of (lateral, up) points.
    stations : (K,) float, optional
        Each plane's station along the alignment (default: the plane index).

    Returns
    -------
    dict
        ``format`` "crossview-profiles", ``stations``: a record per plane: ``station``,
        ``closed`` (the plane holds a closed profile), ``area``, ``design_area``,
        ``overbreak_area`` and ``underbreak_area`` (measured outside / inside the design),
        ``max_overbreak`` and ``max_underbreak`` (largest distance of a measured point outside
        / inside the design's outline, >= 0), ``max_deviation`` (the larger, signed: + out).
        Lengths in the model's units; None where the plane has no closed profile.

    Notes
    -----
    The measured profile is the largest closed loop of the plane (the lining's inner
    surface); open pieces are left out, and the record says ``closed`` false.
    """
    if len(model) and all(abs(model.planes[k].normal[2]) > 1e-6 for k in range(len(model))):
        raise InputError("model: its planes are not profile planes (a tunnel's profiles have horizontal normals: "
                         "guide planes on the alignment, such as a campaign's planes.toml)")
    design = shapely.Polygon(np.asarray(design_profile, float))
    if not design.is_valid or design.area <= 0:
        raise InputError("design profile: not a simple closed polygon of positive area")
    outline = design.boundary
    out = []
    for k in range(len(model)):
        plane = model.planes[k]
        st = float(k if stations is None else stations[k])
        loops = [c for c in model[k] if c.closed and len(c.points) >= 3]
        rec = {"station": st, "plane": k, "closed": bool(loops)}
        if not loops or abs(plane.normal[2]) > 1e-6:
            out.append({**rec, "closed": False, **{key: None for key in (
                "area", "design_area", "overbreak_area", "underbreak_area", "max_overbreak", "max_underbreak",
                "max_deviation")}})
            continue
        polys = [shapely.Polygon(_profile_2d(c.points, plane.origin, plane.normal)) for c in loops]
        meas = max(polys, key=lambda p: abs(p.area))
        if not meas.is_valid:
            meas = meas.buffer(0)
        q = shapely.get_coordinates(meas.exterior if meas.geom_type == "Polygon" else meas.boundary)
        dist = shapely.distance(outline, shapely.points(q))
        inside = shapely.contains_xy(design, q[:, 0], q[:, 1])
        signed = np.where(inside, -dist, dist)
        over, under = float(max(signed.max(), 0.0)), float(max(-signed.min(), 0.0))
        out.append({**rec, "area": float(meas.area), "design_area": float(design.area),
                    "overbreak_area": float(shapely.difference(meas, design).area),
                    "underbreak_area": float(shapely.difference(design, meas).area),
                    "max_overbreak": over, "max_underbreak": under,
                    "max_deviation": over if over >= under else -under})
    return {"format": "crossview-profiles", "version": 1, "units": model.units, "stations": out}


def campaign_design(folder) -> tuple[np.ndarray, dict]:
    """(design profile, campaign.json's content) of a campaign folder."""
    folder = Path(folder)
    meta = folder / "campaign.json"
    try:
        info = json.loads(meta.read_text())
        prof = np.loadtxt(folder / "design-profile.csv", delimiter=",", skiprows=1, ndmin=2)
    except (OSError, ValueError) as exc:
        raise FileFormatError(f"{folder}: not a campaign folder ({exc})") from None
    if info.get("format") != "crossview-campaign":
        raise FileFormatError(f"{meta}: format {info.get('format')!r} is not 'crossview-campaign'")
    return prof, info
