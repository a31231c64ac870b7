"""Range noise of a scanner: Gaussian noise, dropouts, quantization, mixed pixels."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..errors import InputError

__all__ = ["NoiseModel", "apply_noise"]

#: Incidence angles are clamped here before tan() so grazing beams stay finite.
_MAX_INCIDENCE = math.radians(89.0)


@dataclass(frozen=True)
class NoiseModel:
    """Seeded, reproducible noise of a range sensor.

    Parameters
    ----------
    sigma : float, file units
        Constant part of the range noise's standard deviation.
    sigma_proportional : float, dimensionless
        Part proportional to range: adds ``sigma_proportional * r``.
    sigma_incidence : float, file units
        Part growing with the incidence angle theta: adds ``sigma_incidence * tan(theta)``
        (theta clamped at 89 degrees).
    dropout : float, probability in [0, 1)
        Chance that a return is lost (becomes NaN), independently per pixel.
    quantization : float, file units
        Range resolution; ranges are rounded to multiples of it (0 = none).
    mixed_pixels : float, probability in [0, 1]
        Chance that a pixel on a depth edge (a 4-neighbour more than
        ``mixed_threshold`` away) returns a blend of the two ranges.
    mixed_threshold : float, file units
        Range difference that counts as a depth edge for ``mixed_pixels``.
    seed : int
        Seed of the random generator; the same seed gives the same image.

    Notes
    -----
    The standard deviation of pixel (i, j) is
    ``sigma + sigma_proportional * r + sigma_incidence * tan(theta)``.
    Noise is applied in the order: mixed pixels, Gaussian noise, quantization,
    dropouts; a noisy range at or beyond the sensor's max range is no return.

    Examples
    --------
    >>> import crossview as cv
    >>> noise = cv.NoiseModel(sigma=0.1, dropout=0.01, seed=7)  # mm of range noise, 1% of beams lost
    >>> noise.is_zero, cv.NoiseModel().is_zero
    (False, True)
    """

    sigma: float = 0.0
    sigma_proportional: float = 0.0
    sigma_incidence: float = 0.0
    dropout: float = 0.0
    quantization: float = 0.0
    mixed_pixels: float = 0.0
    mixed_threshold: float = 1.0
    seed: int = 0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "seed":
                if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
                    raise InputError(f"noise.seed: must be a non-negative integer, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise InputError(f"noise.{f.name}: expected a finite number, got {v!r}")
            if v < 0:
                raise InputError(f"noise.{f.name}: must not be negative, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        if self.dropout >= 1:
            raise InputError(f"noise.dropout: must be below 1, got {self.dropout!r}")
        if self.mixed_pixels > 1:
            raise InputError(f"noise.mixed_pixels: must be at most 1, got {self.mixed_pixels!r}")
        if self.mixed_threshold <= 0:
            raise InputError(f"noise.mixed_threshold: must be positive, got {self.mixed_threshold!r}")

    @property
    def is_zero(self) -> bool:
        return not (self.sigma or self.sigma_proportional or self.sigma_incidence or self.dropout
                    or self.quantization or self.mixed_pixels)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "NoiseModel":
        names = {f.name for f in fields(cls)}
        for k in d:
            if k not in names:
                raise InputError(f"noise.{k}: unknown key (allowed: {', '.join(sorted(names))})")
        return cls(**d)


def apply_noise(ranges: np.ndarray, incidence: np.ndarray, noise: NoiseModel,
                max_range: float = math.inf) -> np.ndarray:
    """Noisy copy of ``ranges``.

    Parameters
    ----------
    ranges : (H, W) float32, file units; NaN = no return
    incidence : (H, W) float32, radians; NaN where there is no return
    noise : NoiseModel
    max_range : float, file units

    Returns
    -------
    (H, W) float32, file units; NaN = no return
    """
    rng = np.random.default_rng(noise.seed)
    r = ranges.astype(np.float64)
    valid = np.isfinite(r)
    if noise.mixed_pixels > 0:
        r = _mix_edges(r, valid, noise, rng)
    sigma = noise.sigma + noise.sigma_proportional * np.where(valid, r, 0.0)
    if noise.sigma_incidence:
        theta = np.minimum(np.nan_to_num(incidence, nan=0.0), _MAX_INCIDENCE)
        sigma = sigma + noise.sigma_incidence * np.tan(theta)
    # Draw for every pixel so that the noise of one pixel does not depend on
    # which other pixels returned (same seed, same pixel, same draw).
    r = r + sigma * rng.standard_normal(r.shape)
    if noise.quantization:
        r = np.round(r / noise.quantization) * noise.quantization
    if noise.dropout:
        r[rng.random(r.shape) < noise.dropout] = np.nan
    r[~(r > 0) | (r >= max_range)] = np.nan
    return r.astype(np.float32)


def _mix_edges(r, valid, noise, rng):
    out = r.copy()
    filled = np.where(valid, r, np.inf)
    for axis in (0, 1):
        for shift in (1, -1):
            other = np.roll(filled, shift, axis=axis)
            # np.roll wraps around; the wrapped row/column is not a neighbour.
            edge_index = 0 if shift == 1 else -1
            if axis == 0:
                other[edge_index, :] = np.inf
            else:
                other[:, edge_index] = np.inf
            near = valid & np.isfinite(other) & (other - r > noise.mixed_threshold)
            pick = near & (rng.random(r.shape) < noise.mixed_pixels)
            w = rng.random(r.shape)
            out[pick] = (w * r + (1 - w) * other)[pick]
    return out
