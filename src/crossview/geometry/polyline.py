"""Small polyline helpers shared by the model and its mesh."""

from __future__ import annotations

import numpy as np

__all__ = ["segment_distance"]


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to segments ``a``-``b``, row by row (all (N, D) arrays)."""
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.where(L2 > 0, L2, 1.0), 0, 1)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)
