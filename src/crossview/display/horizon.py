"""Floating-horizon rendering of a range image (hidden-line removal by horizons)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import InputError

__all__ = ["floating_horizon"]


def floating_horizon(ranges, step: int | None = None, height: float = 0.25, shear: float = 0.1,
                     size: tuple[int, int] | None = None) -> np.ndarray:
    """Hidden-line picture of a range image as a surface of profiles.

    Each ``step``-th image row is a profile: its columns run across the
    picture and its nearness (``max range - range``) rises above the profile's
    base line. Profiles are drawn front to back (last image row first, as the
    lower rows of a scanner's image are the nearer ones) with the classic
    floating-horizon rule: a point is drawn only where it lies above every
    profile drawn so far (upper horizon) or below every one (lower horizon);
    the horizons then float to include it.

    Parameters
    ----------
    ranges : (H, W) float, any unit; NaN = no return (breaks the profile)
    step : int, optional
        Image rows per profile; default: one profile per 1/64 of the rows.
    height : float
        Height of the nearest return above its base line, as a fraction of the
        picture height.
    shear : float
        Sideways shift of the back profile, as a fraction of the picture width
        taken up by the depth axis.
    size : (rows, cols), optional
        Picture size in pixels; default (H + H/3, W + W/8).

    Returns
    -------
    (rows, cols) uint8
        Black lines (0) on white (255).

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> pic = cv.floating_horizon(np.full((20, 30), 100.0))
    >>> pic.dtype, pic.ndim
    (dtype('uint8'), 2)
    """
    r = np.asarray(ranges, dtype=np.float64)
    if r.ndim != 2 or r.shape[0] < 2 or r.shape[1] < 2:
        raise InputError(f"ranges: expected a 2-D array of at least 2 x 2, got shape {r.shape}")
    if step is None:
        step = max(1, r.shape[0] // 64) if r.ndim == 2 else 1
    if isinstance(step, bool) or not isinstance(step, (int, np.integer)) or step < 1:
        raise InputError(f"step: must be a positive integer, got {step!r}")
    if not 0 < height < 1:
        raise InputError(f"height: must lie strictly between 0 and 1, got {height!r}")
    if not 0 <= shear < 1:
        raise InputError(f"shear: must lie in [0, 1), got {shear!r}")
    H, W = r.shape
    rows, cols = size if size is not None else (H + H // 3, W + W // 8)
    valid = np.isfinite(r)
    if valid.any():
        lo, hi = r[valid].min(), r[valid].max()
        near = np.where(valid, (hi - r) / (hi - lo) if hi > lo else 1.0, np.nan)
    else:
        near = np.full(r.shape, np.nan)
    canvas = np.full((rows, cols), 255, np.uint8)
    profiles = np.arange(H - 1, -1, -step)
    _render(near[profiles], profiles.astype(np.float64) / max(H - 1, 1), canvas, float(height), float(shear))
    return canvas


@njit(cache=True)
def _render(near, depth, canvas, height, shear):
    # Screen coordinates with y up: base line of a profile at depth d (0 back,
    # 1 front) sits at y = (1 - d) * (1 - height) * rows, shifted right by
    # (1 - d) * shear * cols; nearness lifts it by height * rows.
    rows, cols = canvas.shape
    n_prof, W = near.shape
    width = cols * (1.0 - shear)
    upper = np.full(cols, -1e30)
    lower = np.full(cols, 1e30)
    ys = np.empty(cols)
    for p in range(n_prof):
        back = 1.0 - depth[p]
        x0 = back * shear * cols
        base = back * (1.0 - height) * (rows - 1)
        for x in range(cols):
            u = (x - x0) / width * (W - 1)
            if u < 0.0 or u > W - 1:
                ys[x] = np.nan
                continue
            j = int(u)
            if j >= W - 1:
                j = W - 2
            f = u - j
            a, b = near[p, j], near[p, j + 1]
            if np.isnan(a) or np.isnan(b):
                ys[x] = np.nan
            else:
                ys[x] = base + height * (rows - 1) * ((1.0 - f) * a + f * b)
        for x in range(cols):
            y = ys[x]
            if np.isnan(y):
                continue
            vis = y > upper[x] or y < lower[x]
            if vis:
                # Join to the previous column with a vertical run so the line has no holes.
                y_prev = ys[x - 1] if x > 0 and not np.isnan(ys[x - 1]) else y
                lo_y = min(y, y_prev)
                hi_y = max(y, y_prev)
                if y > upper[x]:
                    lo_y = max(lo_y, min(upper[x], y))
                elif y < lower[x]:
                    hi_y = min(hi_y, max(lower[x], y))
                for yy in range(int(round(lo_y)), int(round(hi_y)) + 1):
                    row = rows - 1 - yy
                    if 0 <= row < rows:
                        canvas[row, x] = 0
        for x in range(cols):
            y = ys[x]
            if not np.isnan(y):
                if y > upper[x]:
                    upper[x] = y
                if y < lower[x]:
                    lower[x] = y
