"""A chart along an alignment: each station's largest overbreak and underbreak."""

from __future__ import annotations

import numpy as np

from ._draw import INK, SUPER

__all__ = ["deviation_picture"]


def deviation_picture(stations, over, under, size=(900, 320), title: str = "", unit: str = "m") -> np.ndarray:
    """RGB chart of the largest overbreak (up, blue) and underbreak (down, red) against the
    station.

    Parameters
    ----------
    stations : (N,) float, metres along the alignment
    over, under : (N,) float, ``unit``
        Per station, how far the measured profile lies outside / inside the design at most
        (both >= 0; NaN where the station has no closed profile, drawn as a grey tick).

    Returns
    -------
    (height, width, 3) uint8
    """
    from PIL import Image, ImageDraw, ImageFont

    s = np.asarray(stations, float)
    o, u = np.asarray(over, float), np.asarray(under, float)
    W, H = (int(v) for v in size)
    S = SUPER
    img = Image.new("RGB", (W * S, H * S), (255, 255, 255))
    d = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=11 * S)
    left, right, top, bottom = 64 * S, 16 * S, 28 * S, 34 * S
    x0, x1, ya, yb = left, W * S - right, top, H * S - bottom
    top_v = float(np.nanmax(np.concatenate([o, u, [1e-3]])))
    scale = (yb - ya) / 2 / top_v
    ym = (ya + yb) / 2
    lo, hi = (float(s.min()), float(s.max())) if len(s) else (0.0, 1.0)
    X = (lambda v: x0 + (x1 - x0) * ((v - lo) / (hi - lo) if hi > lo else 0.5))
    d.line([(x0, ym), (x1, ym)], fill=INK, width=S)
    d.line([(x0, ya), (x0, yb)], fill=INK, width=S)
    for frac in (-1, -0.5, 0, 0.5, 1):
        y = ym - frac * top_v * scale
        label = f"{frac * top_v * (1000 if unit == 'm' else 1):+.0f}" + (" mm" if unit == "m" else f" {unit}")
        d.line([(x0 - 4 * S, y), (x0, y)], fill=INK, width=S)
        d.text((x0 - 8 * S - d.textlength(label, font=font), y - 7 * S), label, fill=INK, font=font)
    for v in np.linspace(lo, hi, 6):
        label = f"{v:.0f}"
        d.text((X(v) - d.textlength(label, font=font) / 2, yb + 6 * S), label, fill=INK, font=font)
    d.text(((x0 + x1) / 2 - 30 * S, yb + 19 * S), "station (m)", fill=INK, font=font)
    bar = max(S, int((x1 - x0) / max(len(s), 1) * 0.6))
    for si, oi, ui in zip(s, o, u):
        x = X(si)
        if not (np.isfinite(oi) and np.isfinite(ui)):
            d.line([(x, ym - 6 * S), (x, ym + 6 * S)], fill=(160, 160, 160), width=S)
            continue
        d.rectangle([x - bar / 2, ym - oi * scale, x + bar / 2, ym], fill=(30, 60, 160))
        d.rectangle([x - bar / 2, ym, x + bar / 2, ym + ui * scale], fill=(200, 40, 40))
    if title:
        d.text((x0, 8 * S), title, fill=INK, font=font)
    return np.asarray(img.resize((W, H), Image.LANCZOS))
