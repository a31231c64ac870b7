"""Optional preprocessing of range images before extraction (scipy / scikit-image)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..errors import InputError
from ..limits import MAX_MEDIAN
from ..rangeimage import RangeImage

__all__ = ["median_ranges", "jump_edge_map"]


def median_ranges(view: RangeImage, size: int = 3) -> RangeImage:
    """A copy of ``view`` with each range replaced by the median of its neighbourhood.

    Parameters
    ----------
    view : RangeImage
    size : int
        Odd window edge, pixels.

    Returns
    -------
    RangeImage
        Same device, pose and metadata. Pixels without a return stay without
        one; only returns enter the medians (a window's missing samples are
        ignored, not counted as zeros).

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> ranges = np.full((5, 5), 100.0, np.float32)
    >>> ranges[2, 2] = 500.0  # an outlier
    >>> view = cv.RangeImage(ranges, cv.PinholeDevice(5, 5, 10, 10, 2, 2), cv.Pose.identity())
    >>> float(cv.median_ranges(view, 3).ranges[2, 2])
    100.0
    """
    if isinstance(size, bool) or not isinstance(size, int) or size < 1 or size % 2 == 0:
        raise InputError(f"size: must be an odd positive integer, got {size!r}")
    if size > MAX_MEDIAN or size > max(view.shape):
        raise InputError(f"size: a median window of {size} pixels is larger than the view ({view.shape[0]} x "
                         f"{view.shape[1]}) or the {MAX_MEDIAN} allowed")
    r = view.ranges.astype(np.float64)
    valid = np.isfinite(r)
    if size == 1 or not valid.any():
        return view
    # Missing samples become +inf and -inf in turn: the median of the two filtered
    # images brackets the median of the valid samples; where they agree it is exact.
    hi = ndimage.median_filter(np.where(valid, r, np.inf), size=size, mode="nearest")
    lo = ndimage.median_filter(np.where(valid, r, -np.inf), size=size, mode="nearest")
    med = np.where(np.isfinite(hi) & np.isfinite(lo), 0.5 * (hi + lo), r)
    return view.with_ranges(np.where(valid, med, np.nan).astype(np.float32))


def jump_edge_map(view: RangeImage, threshold: float | None = None, sigma: float = 0.0) -> np.ndarray:
    """Pixels on jump edges, from the Laplacian of the range image.

    Parameters
    ----------
    view : RangeImage
    threshold : float, view units, optional
        absolute Laplacian above which a pixel is on a jump edge. Default: 8 times the
        range footprint of one pixel at the largest range (``r * dtheta``),
        well above what a smooth surface gives.
    sigma : float, pixels
        Gaussian smoothing before the Laplacian (0 = none; use about 1 on noisy data).

    Returns
    -------
    (H, W) bool
        True on jump edges and next to missing data (where the Laplacian is undefined).

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> depth = np.full((8, 8), 100.0)
    >>> depth[:, 4:] = 300.0  # a step: an occlusion boundary between columns 3 and 4
    >>> edges = cv.jump_edge_map(cv.RangeImage.from_depth(depth, 100, 100, 3.5, 3.5))
    >>> np.flatnonzero(edges.any(axis=0)).tolist()
    [3, 4]
    """
    r = view.ranges.astype(np.float64)
    valid = np.isfinite(r)
    if not valid.any():
        return np.zeros(view.shape, bool)
    fill = np.where(valid, r, np.nanmax(r))
    lap = ndimage.gaussian_laplace(fill, sigma) if sigma > 0 else ndimage.laplace(fill)
    if threshold is None:
        threshold = 8.0 * float(np.nanmax(r)) * view.device.angular_step()
    if not threshold > 0:
        raise InputError(f"threshold: must be positive, got {threshold!r}")
    near_missing = ndimage.binary_dilation(~valid) & valid
    return (np.abs(lap) > threshold) & valid | near_missing
