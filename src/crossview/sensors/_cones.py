"""Kernels of a device's beam geometry: the cones holding each tile's beams
(DeviceModel.beam_cones), a grid's unit beams and their neighbours' chords."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def tile_cones(d, tile, overlap):
    """(axes (TH, TW, 3), angles (TH, TW)) of unit directions ``d`` (H, W, 3) float64: per
    tile, the normalised mean of its finite beams (``tile`` + ``overlap`` pixels a side,
    clipped at the grid's edge) and the largest angle of one from it; NaN for a tile of none."""
    H, W = d.shape[0], d.shape[1]
    TH, TW = -(-H // tile), -(-W // tile)
    axes = np.full((TH, TW, 3), np.nan)
    angles = np.full((TH, TW), np.nan)
    for a in range(TH):
        i0, i1 = a * tile, min(a * tile + tile + overlap, H)
        for b in range(TW):
            j0, j1 = b * tile, min(b * tile + tile + overlap, W)
            sx = sy = sz = 0.0
            n = 0
            for i in range(i0, i1):
                for j in range(j0, j1):
                    x, y, z = d[i, j, 0], d[i, j, 1], d[i, j, 2]
                    if np.isfinite(x) and np.isfinite(y) and np.isfinite(z):
                        sx += x
                        sy += y
                        sz += z
                        n += 1
            if n == 0:
                continue
            L = np.sqrt(sx * sx + sy * sy + sz * sz)
            if not L > 0.0:
                continue
            ax, ay, az = sx / L, sy / L, sz / L
            lo = np.inf
            for i in range(i0, i1):
                for j in range(j0, j1):
                    c = d[i, j, 0] * ax + d[i, j, 1] * ay + d[i, j, 2] * az
                    if c < lo:  # (False for NaN: empty beams are left out)
                        lo = c
            axes[a, b, 0], axes[a, b, 1], axes[a, b, 2] = ax, ay, az
            angles[a, b] = np.arccos(min(max(lo, -1.0), 1.0))
    return axes, angles


@njit(cache=True, nogil=True)
def neighbour_chords(d):
    """(along rows (H, W - 1), down columns (H - 1, W)) float64: the chord between each beam of
    ``d`` (H, W, 3) float64 and its neighbour, ``|d[i, j + 1] - d[i, j]|`` and
    ``|d[i + 1, j] - d[i, j]|``, summed as numpy's ``linalg.norm(., axis=-1)`` sums,
    ``(x * x + y * y) + z * z`` (the same bits; its reduction over an axis of three strides
    through memory, 5x slower); NaN where a beam has none."""
    H, W = d.shape[0], d.shape[1]
    along = np.empty((H, max(W - 1, 0)))
    down = np.empty((max(H - 1, 0), W))
    for i in range(H):
        for j in range(W):
            if j + 1 < W:
                x = d[i, j + 1, 0] - d[i, j, 0]
                y = d[i, j + 1, 1] - d[i, j, 1]
                z = d[i, j + 1, 2] - d[i, j, 2]
                along[i, j] = np.sqrt((x * x + y * y) + z * z)
            if i + 1 < H:
                x = d[i + 1, j, 0] - d[i, j, 0]
                y = d[i + 1, j, 1] - d[i, j, 1]
                z = d[i + 1, j, 2] - d[i, j, 2]
                down[i, j] = np.sqrt((x * x + y * y) + z * z)
    return along, down


@njit(cache=True, nogil=True, error_model="numpy")  # (a zero vector: 0 / 0, NaN, as numpy divides)
def unit_directions(d):
    """(H, W, 3) float64: the vectors of ``d`` (H, W, 3) float64 as unit directions to float32
    precision (GridDevice's beams): a vector within 3e-7 of unit length as it is, any other over
    its length (summed as :func:`neighbour_chords` sums), each component then rounded to
    float32; all NaN for a vector with a component that is not finite after that. The same
    values as numpy's ``where(|n - 1| <= 3e-7, d, d / n).astype(float32).astype(float64)``, in
    one pass."""
    H, W = d.shape[0], d.shape[1]
    out = np.empty((H, W, 3))
    for i in range(H):
        for j in range(W):
            x, y, z = d[i, j, 0], d[i, j, 1], d[i, j, 2]
            n = np.sqrt((x * x + y * y) + z * z)
            if not abs(n - 1.0) <= 3e-7:
                x, y, z = x / n, y / n, z / n
            x, y, z = np.float64(np.float32(x)), np.float64(np.float32(y)), np.float64(np.float32(z))
            if np.isfinite(x) and np.isfinite(y) and np.isfinite(z):
                out[i, j, 0], out[i, j, 1], out[i, j, 2] = x, y, z
            else:
                out[i, j, 0] = out[i, j, 1] = out[i, j, 2] = np.nan
    return out
