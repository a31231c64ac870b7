"""Picture of one plane of a model in its own (u, v) frame: curves, gaps and their lengths."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .._numbers import nice
from ._draw import GAP, INK, SUPER, dashed

__all__ = ["plane_picture"]

_CLOSED = (30, 60, 160)
_OPEN = (20, 20, 20)


def plane_picture(model, k: int, size=(700, 600), title: str = "") -> np.ndarray:
    """RGB picture of plane ``k``'s curves in the plane's (u, v) frame, u right and v up.

    Parameters
    ----------
    model : CrossSectionModel
    k : int
        Plane index (negative counts from the end, as in a list).
    size : (width, height), pixels
    title : str, optional
        Put before the plane's own line (its index, position, state).

    Returns
    -------
    (height, width, 3) uint8
        Closed loops blue, open pieces black with their first point marked, gaps dashed red
        from tail to head, each labelled with its length and end reasons; u and v axes with
        ticks in the model's units at one scale (a circle stays round).

    Notes
    -----
    Seen from the plane's +normal side, the material lies on each curve's left
    (docs/sections.md): outer loops run counter-clockwise, holes clockwise.
    """
    from PIL import Image, ImageDraw, ImageFont

    K = len(model)
    if not isinstance(k, (int, np.integer)) or not -K <= int(k) < K:
        raise InputError(f"plane: expected an index in 0..{K - 1}, got {k!r}")
    k = int(k) % K
    W, H = (int(v) for v in size)
    if W < 64 or H < 64:
        raise InputError(f"size: at least 64 x 64 pixels, got {size!r}")
    S = SUPER
    img = Image.new("RGB", (W * S, H * S), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=11 * S)
    plane = model.planes[k]
    curves = model[k]
    gaps = model.gaps(k)
    pts = [c.points2d for c in curves] + [plane.to_2d([g.start, g.end]) for g in gaps]
    units = model.units or ""
    head = f"plane {k}"
    h = getattr(model.planes, "heights", None)
    if h is not None:
        head += f" at {float(h[k]):g} {units}".rstrip()
    state = "closed" if model.plane_closed(k) else f"open, {len(gaps)} gap{'s' if len(gaps) != 1 else ''}"
    area = model.area(k)
    head += f": {state}, completeness {100 * model.plane_completeness(k):.1f}%"
    if area is not None:
        head += f", area {area:.6g}" + (f" {units}^2" if units else "")
    draw.text((10 * S, 8 * S), f"{title}: {head}" if title else head, fill=INK, font=font)
    left, bottom, top, right_m = 56 * S, 40 * S, 30 * S, 20 * S
    if not pts:
        draw.text((left, H * S / 2), "no curve on this plane", fill=INK, font=font)
        return np.asarray(img.resize((W, H), Image.LANCZOS))
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = np.maximum(hi - lo, 1e-9)
    lo, hi = lo - 0.05 * span, hi + 0.05 * span
    span = hi - lo
    scale = min((W * S - left - right_m) / span[0], (H * S - top - bottom) / span[1])
    ox = left + 0.5 * ((W * S - left - right_m) - span[0] * scale)
    oy = H * S - bottom - 0.5 * ((H * S - top - bottom) - span[1] * scale)

    def screen(q):
        q = np.asarray(q, float)
        return np.column_stack([ox + (q[:, 0] - lo[0]) * scale, oy - (q[:, 1] - lo[1]) * scale])

    # the axes: u along the bottom, v along the left, ticks at round steps
    step = nice(max(span) / 5)
    x0, y0 = screen(lo[None])[0]
    x1, y1 = screen(hi[None])[0]
    draw.line([(x0, y0), (x1, y0)], fill=INK, width=S)
    draw.line([(x0, y0), (x0, y1)], fill=INK, width=S)
    for t in np.arange(np.ceil(lo[0] / step) * step, hi[0], step):
        x = screen([[t, lo[1]]])[0][0]
        draw.line([(x, y0), (x, y0 + 4 * S)], fill=INK, width=S)
        label = f"{t:g}"
        draw.text((x - draw.textlength(label, font=font) / 2, y0 + 6 * S), label, fill=INK, font=font)
    for t in np.arange(np.ceil(lo[1] / step) * step, hi[1], step):
        y = screen([[lo[0], t]])[0][1]
        draw.line([(x0 - 4 * S, y), (x0, y)], fill=INK, width=S)
        label = f"{t:g}"
        draw.text((x0 - 6 * S - draw.textlength(label, font=font), y - 7 * S), label, fill=INK, font=font)
    draw.text((x1 - 40 * S, y0 + 20 * S), f"u ({units})" if units else "u", fill=INK, font=font)
    draw.text((8 * S, y1 - 2 * S), f"v ({units})" if units else "v", fill=INK, font=font)
    for g in gaps:
        p, q = screen(plane.to_2d([g.start, g.end]))
        dashed(draw, p, q, GAP, width=2 * S, dash=5 * S)
        for x, y in (p, q):
            draw.ellipse([x - 2.5 * S, y - 2.5 * S, x + 2.5 * S, y + 2.5 * S], fill=GAP)
        mid = 0.5 * (p + q)
        label = f"{g.length:.3g} {units} ({g.reasons[0]}, {g.reasons[1]})".replace("  ", " ")
        draw.text((mid[0] + 4 * S, mid[1] + 2 * S), label, fill=GAP, font=font)
    for c in curves:
        q = screen(c.points2d)
        if c.closed:
            q = np.vstack([q, q[:1]])
        draw.line([tuple(p) for p in q], fill=_CLOSED if c.closed else _OPEN, width=S)
        if not c.closed:
            x, y = q[0]
            draw.rectangle([x - 2 * S, y - 2 * S, x + 2 * S, y + 2 * S], outline=_OPEN, width=S)
    return np.asarray(img.resize((W, H), Image.LANCZOS))
