"""New observations: a view's curve sections as pieces with footprint, position sigma and weight."""

from __future__ import annotations

import math

import numpy as np

from ..rangeimage import RangeImage
from ..sections import EndReason, Sections
from ._kernels import observation_weights
from .pieces import Piece

__all__ = ["observations", "range_sigma", "table_observations"]


def range_sigma(view: RangeImage) -> float:
    """The view's range sigma (model units) from its noise model; 0 without one."""
    n = view.noise
    if n is None:
        return 0.0
    # a typical range for the proportional term: every 7th row and column is plenty
    sample = view.ranges[::7, ::7]
    r = float(np.nanmedian(sample)) if np.isfinite(sample).any() else 0.0
    return float(n.sigma + n.sigma_proportional * r + n.quantization / math.sqrt(12.0))


def observations(sections: Sections, planes, view: RangeImage, step: float, sigma_r: float) -> dict:
    """Each plane's new curves (two points or more) as pieces with per-point footprint,
    position sigma and weight: {plane: [Piece, ...]}, all computed in one pass over the
    sections' curve table."""
    return table_observations(sections.table, planes, view.pose.translation, step, sigma_r)


def table_observations(table, planes, sensor, step: float, sigma_r: float) -> dict:
    """:func:`observations` from a curve table (plane coordinates and a ``ranges`` column)
    and the sensor's position: each curve's observations depend on that curve alone, so any
    subset of a view's curves gives those curves' pieces as the whole view does."""
    if len(table) and table.sizes.min() < 2:
        table = table.take(table.sizes >= 2)
    if not len(table):
        return {}
    offsets, q = table.offsets, np.ascontiguousarray(table.points2d, np.float64)
    # a point's in-plane beam (from the sensor to it) is its plane coordinates minus the
    # sensor's on that plane
    sensor2d = planes.to_2d_all(np.asarray(sensor, float))[table.plane.astype(np.int64)]
    fp, sig, w, leaps = observation_weights(q, sensor2d, np.ascontiguousarray(table.columns["ranges"], np.float64),
                                            offsets, ~table.closed, float(step), float(sigma_r), _LEAP)
    for a in (fp, sig, w):  # (read-only as the kernels take them: no view made per merge)
        a.flags.writeable = False
    out: dict[int, list] = {}
    label = EndReason.label_of
    closed, plane, ends = table.closed.tolist(), table.plane.tolist(), table.ends.tolist()  # (scalar work)
    for c, (a, b, n_leaps) in enumerate(zip(offsets[:-1].tolist(), offsets[1:].tolist(), leaps.tolist())):
        head, tail = ("", "") if closed[c] else (label(ends[c][0]), label(ends[c][1]))
        p = Piece(q[a:b], w[a:b], fp[a:b], sig[a:b], closed[c], head, tail)
        out.setdefault(plane[c], []).extend(_split_at_leaps(p) if n_leaps else [p])
    return out


#: tan(85 deg): a surface seen at a steeper incidence than this is taken as a depth edge (the
#: extraction's jump-edge rule, docs/sections.md).
_LEAP = float(np.tan(np.radians(85.0)))


def _split_at_leaps(p: Piece) -> list:
    """Cut an observation where one segment is longer than a surface at 85 degrees incidence
    makes between two beams (tan 85 x footprint): a depth edge the range test let through, a
    curve bridging the gap between two thin parts (the bunny's ears) seen edge on."""
    q = np.asarray(p.pts, float)
    if len(q) < 2:
        return []
    seg = np.linalg.norm(np.diff(np.vstack([q, q[:1]]) if p.closed else q, axis=0), axis=1)
    fp = np.asarray(p.fp, float)
    reach = _LEAP * np.maximum(fp, np.roll(fp, -1))[:len(seg)]
    leaps = np.flatnonzero(seg > reach)
    if not len(leaps):
        return [p]
    if p.closed:  # open the loop after its first leap
        s = int(leaps[0]) + 1
        p = Piece(np.roll(p.pts, -s, axis=0), np.roll(p.w, -s), np.roll(p.fp, -s), np.roll(p.sig, -s), False,
                  "jump", "jump")
        leaps = (leaps[1:] - s) % len(q)
        leaps = np.sort(leaps[leaps < len(q) - 1])
    bounds = np.concatenate([[0], leaps + 1, [len(p)]])
    out = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b - a >= 2:
            part = p.sub(int(a), int(b))
            part.head = part.head if a == 0 else "jump"
            part.tail = part.tail if b == len(p) else "jump"
            out.append(part)
    return out
