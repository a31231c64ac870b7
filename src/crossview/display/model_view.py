"""Picture of a cross-section model: its curves in 3-D, gaps marked, with axes and a scale."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ._draw import GAP, INK, SUPER, dashed, scale_bar

__all__ = ["model_picture", "view_axes"]

_CLOSED = (30, 60, 160)
_OPEN = (20, 20, 20)
_GAP, _INK, _SUPER = GAP, INK, SUPER


def view_axes(up, azimuth: float, elevation: float):
    """(right, screen_up) unit (3,) vectors of an orthographic view, modeling frame.

    ``up`` is drawn pointing up when ``elevation`` is 0 (and tilted towards the viewer for
    a positive elevation, which looks down on the planes); ``azimuth`` turns the viewing
    direction about ``up``, in degrees from the modeling axis least aligned with it (x when
    ``up`` is z, so that azimuth -60, elevation 25 is the seed pictures' view).
    """
    u = np.asarray(up, np.float64).reshape(3)
    n = np.linalg.norm(u)
    if not (np.isfinite(n) and n > 0):
        raise InputError(f"up: expected a non-zero direction, got {up!r}")
    u = u / n
    ref = np.eye(3)[int(np.argmin(np.abs(u)))]
    e1 = ref - (ref @ u) * u
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)  # (e1, e2, up) right-handed
    a, e = math.radians(azimuth), math.radians(elevation)
    right = math.cos(a) * e1 + math.sin(a) * e2
    toward = np.cross(u, right)  # horizontal, away from the viewer
    screen_up = math.cos(e) * u - math.sin(e) * toward
    return right, screen_up


def _family_up(planes) -> np.ndarray:
    """The direction drawn up: a parallel family's normal, a radial family's axis, a guide
    curve's overall direction; z otherwise."""
    for attr in ("normal", "axis"):
        v = getattr(planes, attr, None)
        if v is not None and np.asarray(v).shape == (3,):
            return np.asarray(v, float)
    pts = getattr(planes, "points", None)
    if pts is not None and len(pts) >= 2:
        d = np.asarray(pts[-1], float) - np.asarray(pts[0], float)
        if np.linalg.norm(d) > 0:
            return d
    return np.array([0.0, 0.0, 1.0])


def model_picture(model, size=(800, 600), azimuth: float = -60.0, elevation: float = 25.0,
                  bounds=None, up=None, annotate: bool = True, title: str = "") -> np.ndarray:
    """RGB picture of every plane's curves, seen orthographically; gaps dashed in red.

    Parameters
    ----------
    model : CrossSectionModel
    size : (width, height), pixels
    azimuth, elevation : float, degrees
        Viewing direction: turned about ``up`` from the modeling axis least aligned with it,
        and raised above the planes (see :func:`view_axes`).
    bounds : (2, 3) array, optional
        Modeling-frame box to frame (default: the model's own bounds), so that pictures of
        the same model after successive views line up.
    up : (3,) array, optional
        Modeling-frame direction drawn up. Default: the plane family's normal (a radial
        family's axis, a guide curve's overall direction), so planes appear level.
    annotate : bool
        Draw the modeling axes, a scale bar in the model's units, and a legend.
    title : str, optional
        Drawn at the top right (a model file's name, the view after which it is drawn).

    Returns
    -------
    (height, width, 3) uint8
        Closed loops blue, open pieces black, gaps (tail to head) dashed red with end dots,
        drawn first so that no gap hides a contour.

    Notes
    -----
    The projection is orthographic: the scale bar measures lengths parallel to the picture
    plane at any depth.
    """
    from PIL import Image, ImageDraw, ImageFont

    W, H = (int(v) for v in size)
    if W < 16 or H < 16:
        raise InputError(f"size: at least 16 x 16 pixels, got {size!r}")
    right, screen_up = view_axes(_family_up(model.planes) if up is None else up, azimuth, elevation)
    S = _SUPER
    img = Image.new("RGB", (W * S, H * S), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    box = model.bounds if bounds is None else np.asarray(bounds, float)
    font = ImageFont.load_default(size=11 * S)
    if np.all(np.isfinite(box)):
        corners = np.array([[x, y, z] for x in box[:, 0] for y in box[:, 1] for z in box[:, 2]])
        sx, sy = corners @ right, corners @ screen_up
        span = max(np.ptp(sx), np.ptp(sy) * W / H, 1e-9)
        margin = 0.8 if annotate else 0.9
        scale = margin * W * S / span
        cx, cy = 0.5 * (sx.min() + sx.max()), 0.5 * (sy.min() + sy.max())

        def screen(P):
            return np.column_stack([W * S / 2 + (P @ right - cx) * scale, H * S / 2 - (P @ screen_up - cy) * scale])

        for g in model.gaps():
            p, q = screen(np.array([g.start, g.end]))
            dashed(draw, p, q, _GAP, width=2 * S, dash=5 * S)
            for x, y in (p, q):
                draw.ellipse([x - 1.5 * S, y - 1.5 * S, x + 1.5 * S, y + 1.5 * S], fill=_GAP)
        for closed in (False, True):  # loops last: the finished model on top
            for k in range(len(model)):
                for c in model[k]:
                    if c.closed != closed:
                        continue
                    q = screen(c.points)
                    if c.closed:
                        q = np.vstack([q, q[:1]])
                    draw.line([tuple(p) for p in q], fill=_CLOSED if c.closed else _OPEN, width=S)
        if annotate:
            scale_bar(draw, font, scale, W * S, H * S, model.units or "", S)
            _axes(draw, font, right, screen_up, H * S, S)
    if annotate:
        _legend(draw, font, model, S)
        if title:
            w = draw.textlength(title, font=font)
            draw.text((W * S - w - 10 * S, 8 * S), title, fill=_INK, font=font)
    return np.asarray(img.resize((W, H), Image.LANCZOS))


def _axes(draw, font, right, screen_up, H, S):
    """The modeling frame's x, y and z as a small triad, bottom left (an axis seen end on is a dot)."""
    o = np.array([34.0 * S, H - 34.0 * S])
    r = 22.0 * S
    for name, axis in zip("xyz", np.eye(3)):
        d = np.array([axis @ right, -(axis @ screen_up)]) * r
        tip = o + d
        draw.line([tuple(o), tuple(tip)], fill=_INK, width=S)
        n = np.hypot(*d)
        off = d / n * 7 * S if n > 1e-6 else np.array([5.0 * S, -5.0 * S])
        draw.text(tuple(tip + off - np.array([3.0 * S, 7.0 * S])), name, fill=_INK, font=font)


def _legend(draw, font, model, S):
    x, y = 10 * S, 8 * S
    for colour, label, is_gap in ((_CLOSED, "closed loop", False), (_OPEN, "open piece", False),
                                  (_GAP, "gap (not seen yet)", True)):
        if is_gap:
            dashed(draw, (x, y + 6 * S), (x + 22 * S, y + 6 * S), colour, 2 * S, 4 * S)
        else:
            draw.line([(x, y + 6 * S), (x + 22 * S, y + 6 * S)], fill=colour, width=S)
        draw.text((x + 28 * S, y), label, fill=_INK, font=font)
        y += 15 * S
    closed = sum(model.plane_closed(k) for k in range(len(model)))
    draw.text((x, y + 2 * S), f"{len(model.views)} views, {closed}/{len(model)} planes closed, "
                              f"completeness {100 * model.completeness:.1f}%", fill=_INK, font=font)
