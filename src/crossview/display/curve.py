"""A small chart: the model's completeness after each view."""

from __future__ import annotations

import numpy as np

from ._draw import INK, SUPER

__all__ = ["completeness_picture"]


def completeness_picture(values, size=(480, 300), title: str = "") -> np.ndarray:
    """RGB chart of completeness (0..1) against the view number, 1 first.

    Returns
    -------
    (height, width, 3) uint8
        Points joined by a line, the y axis from 0 to 100% with ticks every 20%, the x axis
        the views; ``title`` at the top.
    """
    from PIL import Image, ImageDraw, ImageFont

    v = np.asarray(list(values), float)
    W, H = (int(s) for s in size)
    S = SUPER
    img = Image.new("RGB", (W * S, H * S), (255, 255, 255))
    d = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=11 * S)
    left, right, top, bottom = 48 * S, 16 * S, 28 * S, 34 * S
    x0, x1, y0, y1 = left, W * S - right, H * S - bottom, top
    d.line([(x0, y0), (x1, y0)], fill=INK, width=S)
    d.line([(x0, y0), (x0, y1)], fill=INK, width=S)
    for pct in range(0, 101, 20):
        y = y0 + (y1 - y0) * pct / 100
        d.line([(x0 - 4 * S, y), (x0, y)], fill=INK, width=S)
        d.text((x0 - 8 * S - d.textlength(f"{pct}%", font=font), y - 7 * S), f"{pct}%", fill=INK, font=font)
    n = len(v)
    X = lambda i: x0 + (x1 - x0) * (i / max(n - 1, 1) if n > 1 else 0.5)
    for i in range(n):
        label = str(i + 1)
        d.text((X(i) - d.textlength(label, font=font) / 2, y0 + 6 * S), label, fill=INK, font=font)
    d.text(((x0 + x1) / 2 - 15 * S, y0 + 19 * S), "view", fill=INK, font=font)
    pts = [(X(i), y0 + (y1 - y0) * float(np.clip(c, 0, 1))) for i, c in enumerate(v)]
    if len(pts) > 1:
        d.line(pts, fill=(30, 60, 160), width=2 * S)
    for x, y in pts:
        d.ellipse([x - 3 * S, y - 3 * S, x + 3 * S, y + 3 * S], fill=(30, 60, 160))
    if title:
        d.text((x0, 8 * S), title, fill=INK, font=font)
    return np.asarray(img.resize((W, H), Image.LANCZOS))
