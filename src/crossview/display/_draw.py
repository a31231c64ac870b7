"""Drawing helpers shared by the pictures (Pillow, drawn at SUPER times the size and shrunk)."""

from __future__ import annotations

import numpy as np

from .._numbers import nice

GAP = (220, 30, 30)
INK = (90, 90, 90)
#: Pictures are drawn this many times larger and shrunk (antialiased lines and text).
SUPER = 2


def dashed(draw, p, q, colour, width, dash):
    d = np.asarray(q, float) - np.asarray(p, float)
    L = float(np.hypot(*d))
    if L == 0:
        return
    n = max(int(L // dash), 1)
    for i in range(0, n, 2):
        a = np.asarray(p) + d * (i / n)
        b = np.asarray(p) + d * (min(i + 1, n) / n)
        draw.line([tuple(a), tuple(b)], fill=colour, width=width)


def scale_bar(draw, font, scale, W, H, units, S):
    """A bar of a round length, about a fifth of the picture wide, bottom right."""
    length = nice(0.2 * W / scale)
    px = length * scale
    x1, y = W - 16 * S, H - 18 * S
    x0 = x1 - px
    draw.line([(x0, y), (x1, y)], fill=INK, width=2 * S)
    for x in (x0, x1):
        draw.line([(x, y - 4 * S), (x, y + 4 * S)], fill=INK, width=S)
    label = f"{length:g} {units}".strip()
    w = draw.textlength(label, font=font)
    draw.text(((x0 + x1) / 2 - w / 2, y - 17 * S), label, fill=INK, font=font)


