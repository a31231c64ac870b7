"""Picture of a cross-section model: its curves in 3-D, gaps marked."""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["model_picture"]

_CLOSED = (30, 60, 160)
_OPEN = (20, 20, 20)
_GAP = (220, 30, 30)


def model_picture(model, size=(800, 600), azimuth: float = -60.0, elevation: float = 25.0,
                  bounds=None) -> np.ndarray:
    """RGB picture of every plane's curves, seen obliquely; gaps in red.

    Parameters
    ----------
    model : CrossSectionModel
    size : (width, height), pixels
    azimuth, elevation : float, degrees
        Viewing direction (orthographic), about the modeling z axis and above the xy plane.
    bounds : (2, 3) array, optional
        Modeling-frame box to frame (default: the model's own bounds), so that pictures of
        the same model after successive views line up.

    Returns
    -------
    (height, width, 3) uint8
        Closed loops blue, open pieces black, gaps (tail to head) red with red end dots.
    """
    from PIL import Image, ImageDraw

    W, H = size
    if W < 16 or H < 16:
        raise InputError(f"size: at least 16 x 16 pixels, got {size!r}")
    a, e = np.radians(azimuth), np.radians(elevation)
    right = np.array([np.cos(a), np.sin(a), 0.0])
    up = np.array([-np.sin(a) * np.sin(e), np.cos(a) * np.sin(e), np.cos(e)])
    box = model.bounds if bounds is None else np.asarray(bounds, float)
    img = Image.new("RGB", (W, H), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    if not np.all(np.isfinite(box)):
        return np.asarray(img)
    corners = np.array([[x, y, z] for x in box[:, 0] for y in box[:, 1] for z in box[:, 2]])
    sx, sy = corners @ right, corners @ up
    span = max(np.ptp(sx), np.ptp(sy), 1e-9)
    scale = 0.9 * min(W, H) / span
    cx, cy = 0.5 * (sx.min() + sx.max()), 0.5 * (sy.min() + sy.max())

    def screen(P):
        return np.column_stack([W / 2 + (P @ right - cx) * scale, H / 2 - (P @ up - cy) * scale])

    for k in range(len(model)):
        for c in model[k]:
            q = screen(c.points)
            if c.closed:
                q = np.vstack([q, q[:1]])
            draw.line([tuple(p) for p in q], fill=_CLOSED if c.closed else _OPEN, width=1)
    for g in model.gaps():
        p, q = screen(np.array([g.start, g.end]))
        draw.line([tuple(p), tuple(q)], fill=_GAP, width=1)
        for x, y in (p, q):
            draw.ellipse([x - 2, y - 2, x + 2, y + 2], fill=_GAP)
    return np.asarray(img)
