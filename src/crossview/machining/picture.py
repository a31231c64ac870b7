"""A picture of a toolpath: from above and from the side, rapids thin grey, cuts coloured by level."""

from __future__ import annotations

import numpy as np

__all__ = ["path_picture"]


def path_picture(tp, size=(1000, 520)) -> np.ndarray:
    """(H, W, 3) uint8: the paths seen from +z (left) and from -y (right); feeds coloured from
    blue (low) to red (high), rapids grey, leads green."""
    from PIL import Image, ImageDraw, ImageFont

    W, H = size
    img = Image.new("RGB", (W, H), (255, 255, 255))
    d = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=12)
    m = tp.moves
    if len(m) < 2:
        return np.asarray(img)
    P = m[:, 1:4]
    lo, hi = tp.stock.lo, np.maximum(tp.stock.hi, P.max(axis=0))
    half = (W - 30) / 2
    scale = min(half / max(hi[0] - lo[0], 1e-9), (H - 60) / max(hi[1] - lo[1], hi[2] - lo[2], 1e-9))
    zlo, zhi = float(P[:, 2].min()), float(tp.stock.hi[2])

    def colour(z, kind, code):
        if code == 0:
            return (190, 190, 190)
        if kind == "lead":
            return (40, 160, 60)
        t = 0.0 if zhi == zlo else float(np.clip((z - zlo) / (zhi - zlo), 0, 1))
        return (int(40 + 190 * t), 60, int(220 - 180 * t))

    for view, ox in ((0, 10), (1, 20 + half)):
        def xy(p):
            return (ox + (p[0] - lo[0]) * scale,
                    H - 30 - ((p[1] - lo[1]) if view == 0 else (p[2] - lo[2])) * scale)
        for k in range(1, len(m)):
            d.line([xy(P[k - 1]), xy(P[k])], fill=colour(P[k, 2], tp.kinds[k], int(m[k, 0])),
                   width=1)
    d.text((10, 8), f"{tp.tool.label()} mm: from above (left) and from the front (right); feeds blue (low) to red "
                    f"(high), rapids grey, leads green", fill=(60, 60, 60), font=font)
    return np.asarray(img)
