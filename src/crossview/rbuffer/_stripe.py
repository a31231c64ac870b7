"""Kernels of the triangulation sensor's image mode: the camera's frames and the stripe found in
them, row by row (no checks: rbuffer/triangulation.py checks and converts)."""

import math

import numpy as np
from numba import njit, prange


@njit(cache=True, inline="always")
def _mix(z):
    # splitmix64's finaliser: a counter-based generator, so every pixel of every frame has its
    # own noise whatever the thread that computes it (the same seed, the same images)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, inline="always")
def _normal(seed, frame, pixel):
    z = _mix(np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(frame) * np.uint64(0xD1B54A32D192ED03)
             + np.uint64(pixel))
    u1 = (float(z >> np.uint64(11)) + 0.5) / 9007199254740992.0
    u2 = float(_mix(z) >> np.uint64(11)) / 9007199254740992.0
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True, inline="always")
def _grey(v):
    # an 8-bit camera: rounded and clipped
    v = math.floor(v + 0.5)
    return 0.0 if v < 0.0 else (255.0 if v > 255.0 else v)


@njit(cache=True)
def background_frame(ambient, sigma, seed, frame):
    """The frame without laser: ambient shading plus noise, 8-bit."""
    H, W = ambient.shape
    out = np.empty((H, W))
    for i in range(H):
        for j in range(W):
            out[i, j] = _grey(ambient[i, j] + sigma * _normal(seed, frame, i * W + j))
    return out


@njit(cache=True, inline="always")
def _laser_value(V, G, E, i, j, nx, nz, h, dx, dz, mx, mz, k2):
    """The laser's grey level on pixel (i, j) with the light plane n . X = h: the sheet's
    Gaussian profile across the plane, averaged over the pixel's width (the surface point's
    distance to the plane moves by n . G across it, G = dV/dcol of the tangent plane); zero
    behind the mirror."""
    e = E[i, j]
    if e <= 0.0:
        return 0.0
    x, z = V[i, j, 0], V[i, j, 2]
    if (x - mx) * dx + (z - mz) * dz <= 0.0:
        return 0.0
    d = nx * x + nz * z - h
    g = abs(nx * G[i, j, 0] + nz * G[i, j, 2])
    q = math.sqrt(k2)
    if q * (abs(d) - 0.5 * g) > 6.5:
        return 0.0
    if q * g < 1e-6:
        return e * math.exp(-k2 * d * d)
    return e * 0.886226925452758 / (q * g) * (math.erf(q * (d + 0.5 * g)) - math.erf(q * (d - 0.5 * g)))


@njit(cache=True)
def laser_frame(V, G, E, ambient, sigma, seed, frame, nx, nz, h, dx, dz, mx, mz, k2):
    """One frame with the laser on (8-bit)."""
    H, W = E.shape
    out = np.empty((H, W))
    for i in range(H):
        for j in range(W):
            out[i, j] = _grey(ambient[i, j] + _laser_value(V, G, E, i, j, nx, nz, h, dx, dz, mx, mz, k2)
                              + sigma * _normal(seed, frame, i * W + j))
    return out


@njit(cache=True, inline="always")
def _peak(row, a, b, skew):
    """Sub-pixel position of the stripe in row[a:b] (one run above the threshold), or NaN.

    A Gaussian through the brightest pixel and its two neighbours (exact for a sampled
    Gaussian profile, and blind to where the threshold cut the run's tails). A run of three
    pixels or more whose brightest pixel is one of its ends (a profile cut short: by a
    shadow's edge, by the surface's; a two-pixel run is a narrow stripe) or whose centre of mass lies more than ``skew`` pixels from the peak (a stripe
    broken over an edge, or two stripes run together) is not one whole stripe on one surface:
    NaN, as a sensor that checks its peaks reports it."""
    m = a
    wsum = 0.0
    jsum = 0.0
    for j in range(a, b):
        if row[j] > row[m]:
            m = j
        wsum += row[j]
        jsum += row[j] * j
    if b - a >= 3 and (m == a or m == b - 1):
        return np.nan
    centre = jsum / wsum
    peak = centre
    if m > 0 and m + 1 < row.shape[0]:
        l, c, r = row[m - 1], row[m], row[m + 1]
        if l > 0.0 and r > 0.0:
            ll, lc, lr = math.log(l), math.log(c), math.log(r)
            den = ll - 2.0 * lc + lr
            if den < 0.0:
                off = 0.5 * (ll - lr) / den
                if -1.0 < off < 1.0:
                    peak = m + off
    return peak if abs(peak - centre) <= skew else np.nan


@njit(cache=True, parallel=True)
def sweep_columns(V, G, E, ambient, background, sigma, seed, thetas, B, b, f, px, cx, k2, threshold, min_run,
                  skew, dark_skip):
    """Per mirror step and camera row, the stripe's column at sub-pixel precision (NaN: none).

    Each step's frame is made with its own noise, the frame without laser subtracted, the
    difference thresholded and scanned along the row: runs of at least ``min_run`` pixels are
    the stripe's candidates, each located by :func:`_peak`; where a row holds several (the
    sheet lighting two surfaces the camera sees on one row), the one nearest the camera is
    kept (the r-buffer's rule). With ``dark_skip`` a pixel the laser does not reach is taken
    as below the threshold without drawing its noise (the caller sets it where the noise of
    two frames would exceed the threshold with a chance under 1e-15)."""
    H, W = E.shape
    K = thetas.shape[0]
    out = np.full((K, H), np.nan)
    for k in prange(K):
        th = thetas[k]
        nx, nz = math.cos(th), math.sin(th)
        h = B * nx + b * nz
        dx, dz = -nz, nx
        row = np.empty(W)
        for i in range(H):
            for j in range(W):
                lit = _laser_value(V, G, E, i, j, nx, nz, h, dx, dz, B, b, k2)
                if dark_skip and lit == 0.0:
                    row[j] = 0.0
                    continue
                row[j] = _grey(ambient[i, j] + lit + sigma * _normal(seed, k, i * W + j)) - background[i, j]
            best = np.inf
            j = 0
            while j < W:
                if row[j] <= threshold:
                    j += 1
                    continue
                a = j
                while j < W and row[j] > threshold:
                    j += 1
                if j - a >= min_run:
                    c = _peak(row, a, j, skew)
                    if c != c:
                        continue
                    phi = math.atan2((c - cx) * px, f)
                    s = math.sin(th + phi)
                    S = h / s if s != 0.0 else -1.0
                    if S > 0.0 and S < best:
                        best = S
                        out[k, i] = c
    return out
