"""A sheet of the model's sections as SVG: one panel per plane, one scale for all."""

from __future__ import annotations

import math
from xml.sax.saxutils import escape

import numpy as np

from .._numbers import nice

PANEL, GUTTER, TOP = 60.0, 14.0, 22.0  # SVG user units (1 = 1 px at 96 dpi)


def svg_sheet(model, title: str = "") -> str:
    """The sheet: panels left to right, top to bottom in plane order, each in its plane's
    (u, v) frame (u right, v up); closed curves blue, open black, gaps dashed red; a scale bar
    in the model's units."""
    K = len(model)
    curves = [model[k] for k in range(K)]
    pts = [c.points2d for cs in curves for c in cs]
    lo = np.min([q.min(axis=0) for q in pts], axis=0) if pts else np.zeros(2)
    hi = np.max([q.max(axis=0) for q in pts], axis=0) if pts else np.ones(2)
    extent = float(max(hi - lo)) or 1.0
    s = (PANEL - 4) / extent
    cols = max(1, math.ceil(math.sqrt(K)))
    rows = max(1, math.ceil(K / cols))
    W = cols * (PANEL + GUTTER) + GUTTER
    H = TOP + rows * (PANEL + GUTTER) + 30
    gaps = {}
    for g in model.gaps():
        gaps.setdefault(g.plane, []).append(g)
    units = model.units or "units"
    head = title or "crossview sections"
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W:.0f}" height="{H:.0f}" viewBox="0 0 {W:.1f} {H:.1f}" '
           'font-family="sans-serif">',
           f'<rect width="{W:.1f}" height="{H:.1f}" fill="white"/>',
           f'<text x="{GUTTER}" y="14" font-size="10">{escape(head)}: {K} planes, completeness '
           f'{100 * model.completeness:.2f}%, {model.closed_planes} closed</text>']

    def xy(k, q):
        r, c = divmod(k, cols)
        x0 = GUTTER + c * (PANEL + GUTTER) + 2
        y0 = TOP + r * (PANEL + GUTTER) + PANEL - 2
        return np.column_stack([x0 + (q[:, 0] - lo[0]) * s, y0 - (q[:, 1] - lo[1]) * s])

    for k in range(K):
        r, c = divmod(k, cols)
        x0, y0 = GUTTER + c * (PANEL + GUTTER), TOP + r * (PANEL + GUTTER)
        h = getattr(model.planes, "heights", None)
        label = f"{k}" + (f": {float(h[k]):g}" if h is not None else "")
        out.append(f'<g id="plane-{k}"><rect x="{x0:.1f}" y="{y0:.1f}" width="{PANEL}" height="{PANEL}" '
                   'fill="none" stroke="#ddd" stroke-width="0.3"/>'
                   f'<text x="{x0:.1f}" y="{y0 - 2:.1f}" font-size="5">{escape(label)}</text>')
        for cu in curves[k]:
            p = xy(k, cu.points2d)
            d = " ".join(f"{a:.2f},{b:.2f}" for a, b in p)
            tag = "polygon" if cu.closed else "polyline"
            colour = "#1f4fbf" if cu.closed else "black"
            out.append(f'<{tag} points="{d}" fill="none" stroke="{colour}" stroke-width="0.4"/>')
        plane = model.planes[k]
        for g in gaps.get(k, []):
            (a, b), (e, f) = xy(k, plane.to_2d([g.start, g.end]))
            out.append(f'<line x1="{a:.2f}" y1="{b:.2f}" x2="{e:.2f}" y2="{f:.2f}" stroke="red" stroke-width="0.5" '
                       f'stroke-dasharray="1.5,1"><title>gap {g.length:.3g} {escape(units)} '
                       f'({escape(", ".join(g.reasons))})</title></line>')
        out.append("</g>")
    L = nice(extent / 3)
    y = H - 16
    out.append(f'<line x1="{GUTTER}" y1="{y}" x2="{GUTTER + L * s:.2f}" y2="{y}" stroke="black" stroke-width="1"/>'
               f'<text x="{GUTTER}" y="{y + 10}" font-size="7">{L:g} {escape(units)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"
