"""Intensity display of a range image: near is bright, no return is marked."""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["intensity_image", "NO_RETURN_COLOUR", "REASON_COLOURS"]

#: Colour of pixels without a return (dark blue, so it is never read as "far").
NO_RETURN_COLOUR = (20, 30, 90)
#: Colours of the missing pixels of a view that says why they are missing (``view.reasons``,
#: a simulated triangulation sensor's): none of them grey, so none is read as a range.
REASON_COLOURS = {"laser_shadow": (235, 140, 20), "camera_occlusion": (40, 170, 210),
                  "shadow_and_occlusion": (200, 40, 60), "undetected": (215, 205, 40)}


def intensity_image(ranges, equalize: bool = False, no_return=NO_RETURN_COLOUR) -> np.ndarray:
    """RGB picture of a range image, near bright and far dark.

    Parameters
    ----------
    ranges : (H, W) float, any length unit; NaN = no return
        A range image's ranges (``view.ranges``).
    equalize : bool
        Histogram-equalize the returns (scikit-image) so that small range
        differences show; the default maps range linearly.
    no_return : (3,) int
        Colour of pixels without a return.

    Returns
    -------
    (H, W, 3) uint8
        Returns map to grey levels 40..255 (the nearest return is 255, the
        farthest 40), so no return can be told from far.

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> pic = cv.intensity_image(np.array([[100.0, 200.0, np.nan]]))
    >>> pic[0, :, 0].tolist()  # near bright, far dark, no return in its own colour
    [255, 40, 20]
    """
    r = np.asarray(ranges, dtype=np.float64)
    if r.ndim != 2:
        raise InputError(f"ranges: expected a 2-D array, got shape {r.shape}")
    valid = np.isfinite(r)
    out = np.empty(r.shape + (3,), np.uint8)
    out[:] = np.asarray(no_return, np.uint8)
    if not valid.any():
        return out
    v = r[valid]
    if equalize:
        from skimage.exposure import equalize_hist

        # equalize_hist maps low values to 0: feed it nearness so near is bright.
        level = equalize_hist(-r, nbins=1024, mask=valid)[valid]
    else:
        lo, hi = v.min(), v.max()
        level = np.ones_like(v) if hi == lo else (hi - v) / (hi - lo)
    grey = np.round(40 + 215 * np.clip(level, 0, 1)).astype(np.uint8)
    out[valid] = grey[:, None]
    return out


def intensity_figure(view, equalize: bool = False, title: str | None = None) -> np.ndarray:
    """:func:`intensity_image` of a range image with a colour bar of its ranges and a title.

    Parameters
    ----------
    view : RangeImage
    equalize : bool
        As :func:`intensity_image`; the bar's ticks then follow the equalized mapping.
    title : str, optional
        Default: the view's name and size.

    Returns
    -------
    (H', W', 3) uint8
        The picture at one pixel per range-image pixel (at least 320 pixels wide: smaller
        images are enlarged by whole steps), a bar at the right from near (top, bright) to
        far with ranges in the view's units, the no-return colour in a box below it.
    """
    from PIL import Image, ImageDraw, ImageFont

    from ._draw import INK

    r = np.asarray(view.ranges, np.float64)
    pic = intensity_image(r, equalize=equalize)
    keys = [("no return", NO_RETURN_COLOUR)]
    reasons = getattr(view, "reasons", None)
    if reasons is not None:
        keys = [("no surface", NO_RETURN_COLOUR)]
        missing = ~np.isfinite(r)
        for code, name in enumerate(view.reason_names):
            colour = REASON_COLOURS.get(name)
            hit = missing & (reasons == code)
            if colour is not None and hit.any():
                pic[hit] = colour
                keys.append((name.replace("_", " "), colour))
    zoom = max(1, int(np.ceil(320 / pic.shape[1])))
    pic = np.repeat(np.repeat(pic, zoom, axis=0), zoom, axis=1)
    h, w = pic.shape[:2]
    pad_top, bar_w, side = 22, 14, 90
    side = 90 if len(keys) == 1 else 150
    H, W = max(h + pad_top + 8, 200) + 16 * (len(keys) - 1), w + side + 16
    img = Image.new("RGB", (W, H), (255, 255, 255))
    img.paste(Image.fromarray(pic), (8, pad_top))
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=11)
    units = getattr(view, "units", "") or ""
    name = title if title is not None else f"{view.name}: {r.shape[0]} x {r.shape[1]} pixels, near is bright"
    draw.text((8, 4), name, fill=INK, font=font)
    valid = np.isfinite(r)
    x0 = w + 18
    top, bottom = pad_top, pad_top + min(h, H - pad_top - 24 - 16 * len(keys))
    if valid.any():
        lo, hi = float(r[valid].min()), float(r[valid].max())
        # the bar: row t (0 at the top) is the grey of the range at t of the way from the nearest
        # to the farthest return, by value (linear) or by rank (equalized): 255 down to 40
        t = np.linspace(0, 1, bottom - top)
        grey = np.round(40 + 215 * (1 - t)).astype(np.uint8)
        for i, g in enumerate(grey):
            draw.line([(x0, top + i), (x0 + bar_w, top + i)], fill=(int(g),) * 3)
        draw.rectangle([x0, top, x0 + bar_w, bottom], outline=INK)
        for frac in (0.0, 0.25, 0.5, 0.75, 1.0):
            y = top + frac * (bottom - top)
            value = float(np.quantile(r[valid], frac)) if equalize else lo + frac * (hi - lo)
            draw.line([(x0 + bar_w, y), (x0 + bar_w + 3, y)], fill=INK)
            draw.text((x0 + bar_w + 5, y - 6), f"{value:.4g}", fill=INK, font=font)
        draw.text((x0, bottom + 4), f"range ({units})" if units else "range", fill=INK, font=font)
    for k, (label, colour) in enumerate(keys):
        y = bottom + 20 + 16 * k
        draw.rectangle([x0, y, x0 + bar_w, y + 10], fill=colour, outline=INK)
        draw.text((x0 + bar_w + 5, y - 1), label, fill=INK, font=font)
    return np.asarray(img)
