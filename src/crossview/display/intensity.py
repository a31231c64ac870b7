"""Intensity display of a range image: near is bright, no return is marked."""

from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = ["intensity_image", "NO_RETURN_COLOUR"]

#: Colour of pixels without a return (dark blue, so it is never read as "far").
NO_RETURN_COLOUR = (20, 30, 90)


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
