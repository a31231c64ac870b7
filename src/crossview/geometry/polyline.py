"""Small polyline helpers shared by the model and its mesh."""

from __future__ import annotations

import numpy as np

__all__ = ["segment_distance", "segment_foot", "signed_area"]


def segment_foot(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point of each segment ``a``-``b`` nearest to ``p``, row by row (all (N, D) arrays;
    ``p`` may be one (D,) point)."""
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(L2 > 0, L2, 1.0), 0, 1)
    return a + t[:, None] * ab


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to segments ``a``-``b``, row by row (all (N, D) arrays)."""
    return np.linalg.norm(p - segment_foot(p, a, b), axis=1)


def signed_area(pts: np.ndarray) -> float:
    """Shoelace area of the closed polygon through ``pts`` (N, 2): positive counter-clockwise."""
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
