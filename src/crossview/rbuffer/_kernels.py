"""Numba kernels of the r-buffer: beam culling, beam set-up and hit bookkeeping.

The kernels called from worker threads are ``nogil`` so that the threads run
them side by side with Embree's casting.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(parallel=True, cache=True)
def cull_beams(dirs, cols, tile, tile_axes, tile_sin, frames, dop, limits, cullable, mask, ranges, ids, incidence):
    """Flag the beams that can meet an object; reset the outputs to "no return".

    Parameters (all in the device frame)
    ----------
    dirs : (N, 3) float64 unit beams of a row-major grid ``cols`` wide.
    tile_axes, tile_sin : (TR, TC, 3), (TR, TC)
        For each ``tile`` x ``tile`` block of beams, a unit axis and the sine
        of a half-angle whose cone holds all the block's beams.
    frames : (K, 3, 3)
        Per object, rows e1, e2, e3: e3 points from the sensor into the object.
    dop, limits : (J, 2), (K, J)
        The object's convex hull seen through the gnomonic projection
        g(u) = (u.e1, u.e2) / u.e3 lies in the polygon dop[j] . g <= limits[k, j].
    cullable : (K,) bool
        False where the projection does not apply (sensor inside or very near
        the hull): every beam is then a candidate.

    Notes
    -----
    A beam that meets the convex hull meets it at a point in front of the
    sensor, whose gnomonic image is the beam's own; the image of a convex hull
    is the hull of its vertices' images, so a beam outside the polygon cannot
    hit the object. Skipping it changes nothing.
    """
    n = dirs.shape[0]
    rows = n // cols
    K = frames.shape[0]
    J = dop.shape[0]
    ntr, ntc = tile_sin.shape
    for b in prange(ntr * ntc):
        br = b // ntc
        bc = b - br * ntc
        r0 = br * tile
        c0 = bc * tile
        r1 = min(r0 + tile, rows)
        c1 = min(c0 + tile, cols)
        # Per object: does this tile's cone miss its silhouette (skip), lie wholly
        # inside it (every beam a candidate), or straddle its outline (test beams)?
        ax = tile_axes[br, bc]
        theta = np.arcsin(min(tile_sin[br, bc], 1.0))
        straddle = 0  # bit k set: test beams against object k
        whole = False
        for k in range(K):
            if not cullable[k]:
                whole = True
                break
            w = ax[0] * frames[k, 2, 0] + ax[1] * frames[k, 2, 1] + ax[2] * frames[k, 2, 2]
            phi = np.arccos(max(-1.0, min(1.0, w)))
            if phi + theta >= 1.4:  # too oblique for the bound below: test its beams one by one
                straddle |= 1 << k
                continue
            gx = (ax[0] * frames[k, 0, 0] + ax[1] * frames[k, 0, 1] + ax[2] * frames[k, 0, 2]) / w
            gy = (ax[0] * frames[k, 1, 0] + ax[1] * frames[k, 1, 1] + ax[2] * frames[k, 1, 2]) / w
            # |dg/dpsi| <= 1 / cos^2(psi) along the arc from the axis to any beam of the tile.
            slack = theta / np.cos(phi + theta) ** 2 * (1.0 + 1e-9) + 1e-12
            out = False
            inner = True
            for j in range(J):
                s_j = dop[j, 0] * gx + dop[j, 1] * gy
                if s_j > limits[k, j] + slack:
                    out = True
                    break
                if s_j > limits[k, j] - slack:
                    inner = False
            if out:
                continue
            if inner:
                whole = True
                break
            straddle |= 1 << k
        for i_r in range(r0, r1):
            for i_c in range(c0, c1):
                i = i_r * cols + i_c
                ranges[i] = np.nan
                ids[i] = -1
                incidence[i] = np.nan
                if whole:
                    mask[i] = True
                    continue
                hit = False
                if straddle:
                    for k in range(K):
                        if not (straddle >> k) & 1:
                            continue
                        w = dirs[i, 0] * frames[k, 2, 0] + dirs[i, 1] * frames[k, 2, 1] + dirs[i, 2] * frames[k, 2, 2]
                        if w <= 0.0:
                            continue
                        gx = (dirs[i, 0] * frames[k, 0, 0] + dirs[i, 1] * frames[k, 0, 1]
                              + dirs[i, 2] * frames[k, 0, 2]) / w
                        gy = (dirs[i, 0] * frames[k, 1, 0] + dirs[i, 1] * frames[k, 1, 1]
                              + dirs[i, 2] * frames[k, 1, 2]) / w
                        inside = True
                        for j in range(J):
                            if dop[j, 0] * gx + dop[j, 1] * gy > limits[k, j]:
                                inside = False
                                break
                        if inside:
                            hit = True
                            break
                mask[i] = hit


@njit(nogil=True, cache=True)
def model_beams(dirs, R, index, out):
    """out[j] = R @ dirs[index[j]] as float32 (the rays handed to Embree)."""
    for j in range(index.shape[0]):
        i = index[j]
        for a in range(3):
            out[j, a] = R[a, 0] * dirs[i, 0] + R[a, 1] * dirs[i, 1] + R[a, 2] * dirs[i, 2]


@njit(nogil=True, cache=True)
def record_hits(index, prim, dirs, R, t, normals, offsets, face_object, reach, ranges, ids, incidence):
    """Ranges, objects and incidence angles of the hit triangles ``prim`` (-1 = miss).

    The range is solved again in float64 against the hit triangle's plane
    (n . x = c), from the float64 beam, so it carries no float32 rounding of
    Embree's ray set-up: the r-buffer's ranges are exact for the tessellation.
    """
    for j in range(index.shape[0]):
        f = prim[j]
        if f < 0:
            continue
        i = index[j]
        d0 = R[0, 0] * dirs[i, 0] + R[0, 1] * dirs[i, 1] + R[0, 2] * dirs[i, 2]
        d1 = R[1, 0] * dirs[i, 0] + R[1, 1] * dirs[i, 1] + R[1, 2] * dirs[i, 2]
        d2 = R[2, 0] * dirs[i, 0] + R[2, 1] * dirs[i, 1] + R[2, 2] * dirs[i, 2]
        nd = normals[f, 0] * d0 + normals[f, 1] * d1 + normals[f, 2] * d2
        if nd == 0.0:
            continue
        r = (offsets[f] - (normals[f, 0] * t[0] + normals[f, 1] * t[1] + normals[f, 2] * t[2])) / nd
        if not (r > 0.0 and r < reach):
            continue
        ranges[i] = r
        ids[i] = face_object[f]
        incidence[i] = np.arccos(min(abs(nd), 1.0))
