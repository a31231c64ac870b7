"""The triangulation laser-stripe sensor: its parameters and the equations that turn a stripe
seen by the camera into a point (the seed's equations 11.1-11.8; derived in
docs/triangulation.md).

Sensor frame = the camera's frame, as every device frame in crossview: origin at the optical
centre, z along the optical axis, x towards increasing image column, y towards increasing
image row. The nodding mirror's axis is parallel to y and passes through (B, 0, b): the laser
sits at the baseline ``B`` from the camera along x, ``b`` ahead of it along z. At mirror step k
the light plane holds the axis and the direction (-sin theta_k, 0, cos theta_k): theta = 0 is
parallel to the optical axis, positive theta turns the plane towards the camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..errors import InputError
from .devices import DeviceModel, check_pixels

__all__ = ["TriangulationDevice", "REASONS", "MODES", "stripe_angle", "image_plane", "column_angle",
           "stripe_range", "triangulate", "project"]

#: Why a grid element has no point, per code (the range image's ``reasons``; docs/triangulation.md).
REASONS = ("measured", "laser_shadow", "camera_occlusion", "shadow_and_occlusion", "no_surface", "undetected")
#: Simulation modes: the camera's images (the physical path) or rays only (the fast path).
MODES = ("image", "geometric")


def _number(key, v, positive=False, nonneg=False):
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
        raise InputError(f"{key}: expected a finite number, got {v!r}")
    if positive and not v > 0:
        raise InputError(f"{key}: must be positive, got {v!r}")
    if nonneg and v < 0:
        raise InputError(f"{key}: must not be negative, got {v!r}")
    return float(v)


def _count(key, v):
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
        raise InputError(f"{key}: must be a positive integer, got {v!r}")
    return int(v)


@dataclass(frozen=True)
class TriangulationDevice(DeviceModel):
    """A laser-stripe triangulation sensor: a light plane swept by a nodding mirror, a camera at
    a baseline from it.

    Parameters
    ----------
    steps : int
        Mirror steps; rows of the range image.
    theta : (2,) float, degrees
        Light-plane angle [first, last] from the optical axis; step k lies at
        ``first + (k + 0.5) * (last - first) / steps`` (equation 11.1). (A mirror turned by
        delta turns the plane by 2 delta: these are the plane's angles.)
    baseline : float, units
        B: the mirror's axis lies ``baseline`` from the optical centre along x.
    offset : float, units
        b: and ``offset`` ahead of it along the optical axis (equation 11.8).
    focal_length : float, units
        f, the camera's focal length.
    image_rows, image_cols : int
        The camera's image size; ``image_rows`` are the range image's columns.
    aspect_ratio_x, aspect_ratio_y : float, units per pixel
        The pixel pitches along the image's columns (x) and rows (y).
    cx, cy : float, pixels
        The image centre (where the optical axis meets the image); default the middle.
    mode : {"image", "geometric"}
        How a scan is simulated (docs/triangulation.md).
    stripe_width : float, units
        Full width of the light sheet between its 1/e^2 points (image mode).
    laser_power, ambient : float, grey levels
        Stripe and ambient brightness on a surface facing the light (image mode; 8-bit camera).
    camera_noise : float, grey levels
        Standard deviation of the camera's noise in each frame (image mode).
    threshold : float, grey levels
        A pixel belongs to the stripe where the laser frame exceeds the frame without laser by
        more than this (image mode).
    seed : int
        Seeds the camera noise (image mode): the same seed, the same images.

    Notes
    -----
    The range image's grid is (mirror step, camera row): element (k, i) is the point the
    camera sees on row i while the light plane is at step k, its range the distance from the
    camera's optical centre, on a :class:`~crossview.sensors.GridDevice` of the camera rays
    through the stripe. Missing elements carry their reason (:data:`REASONS`).

    Examples
    --------
    >>> import crossview as cv
    >>> dev = cv.TriangulationDevice(steps=64, theta=(10, 30), baseline=100, focal_length=16,
    ...                              image_rows=48, image_cols=64, aspect_ratio_x=0.02, aspect_ratio_y=0.02)
    >>> dev.shape  # (mirror steps, camera rows)
    (64, 48)
    >>> p = cv.triangulate(dev, step=31.5, col=dev.cx, row=dev.cy)  # theta = 20 deg, on the optical axis
    >>> [round(float(v), 3) for v in p]  # z = B / tan(theta)
    [0.0, 0.0, 274.748]
    """

    type: ClassVar[str] = "triangulation"
    steps: int
    theta: tuple
    baseline: float
    focal_length: float
    image_rows: int
    image_cols: int
    aspect_ratio_x: float
    aspect_ratio_y: float
    offset: float = 0.0
    cx: float | None = None
    cy: float | None = None
    mode: str = "geometric"
    stripe_width: float = 1.0
    laser_power: float = 180.0
    ambient: float = 40.0
    camera_noise: float = 1.0
    threshold: float = 12.0
    seed: int = 0

    def __post_init__(self):
        s = object.__setattr__
        s(self, "steps", _count("steps", self.steps))
        s(self, "image_rows", _count("image_rows", self.image_rows))
        s(self, "image_cols", _count("image_cols", self.image_cols))
        check_pixels(self.steps, self.image_rows, "steps x image_rows")
        check_pixels(self.image_rows, self.image_cols, "image_rows x image_cols")
        th = self.theta
        if not isinstance(th, (list, tuple)) or len(th) != 2:
            raise InputError(f"theta: expected [first, last] in degrees, got {th!r}")
        th = tuple(_number("theta", v) for v in th)
        if th[0] == th[1]:
            raise InputError(f"theta: first and last must differ, got {list(th)}")
        if max(abs(v) for v in th) >= 90:
            raise InputError(f"theta: light planes must lie within 90 degrees of the optical axis, got {list(th)}")
        s(self, "theta", th)
        for k in ("baseline", "offset"):
            s(self, k, _number(k, getattr(self, k)))
        for k in ("focal_length", "aspect_ratio_x", "aspect_ratio_y", "stripe_width"):
            s(self, k, _number(k, getattr(self, k), positive=True))
        for k in ("laser_power", "ambient", "camera_noise", "threshold"):
            s(self, k, _number(k, getattr(self, k), nonneg=True))
        s(self, "cx", (self.image_cols - 1) / 2.0 if self.cx is None else _number("cx", self.cx))
        s(self, "cy", (self.image_rows - 1) / 2.0 if self.cy is None else _number("cy", self.cy))
        if self.mode not in MODES:
            raise InputError(f"mode: {self.mode!r} is not one of {', '.join(MODES)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)):
            raise InputError(f"seed: expected an integer, got {self.seed!r}")
        if self.baseline == 0 and self.offset == 0:
            raise InputError("baseline: the laser sits at the camera's optical centre (baseline and offset 0): "
                             "nothing to triangulate")
        self._check_planes()

    def _check_planes(self):
        """Refuse a sweep whose light planes hold the optical centre (the stripe would not move
        with depth) or never cross the camera's field in front of it."""
        th = np.radians(self.angles())
        h = self.baseline * np.cos(th) + self.offset * np.sin(th)
        # h is the optical centre's distance to the plane: near zero, the camera sees the plane
        # edge-on and the stripe hardly moves with depth (a thousandth of the laser's distance:
        # a triangulation angle under 0.06 degrees)
        if np.any(np.abs(h) <= 1e-3 * math.hypot(self.baseline, self.offset)):
            k = int(np.argmin(np.abs(h)))
            raise InputError(f"theta: the camera sees the light plane of step {k} ({self.angles()[k]:.4g} degrees) "
                             f"edge-on: it passes {abs(h[k]):.3g} from the optical centre (baseline "
                             f"{self.baseline:g}, offset {self.offset:g}), nothing to triangulate")
        # The stripe on the middle row at depth z: tan(phi) = (h / z - sin theta) / cos theta
        # (the plane x cos theta + z sin theta = h); z runs from 0+ to infinity, so tan(phi)
        # sweeps from sign(h) * infinity to -tan(theta).
        lo = (-0.5 - self.cx) * self.aspect_ratio_x / self.focal_length
        hi = (self.image_cols - 0.5 - self.cx) * self.aspect_ratio_x / self.focal_length
        seen = [(h_ > 0 and -math.tan(t) < hi) or (h_ < 0 and -math.tan(t) > lo) for t, h_ in zip(th, h)]
        if not any(seen):
            raise InputError(f"theta: the stripe stays outside the camera's image at every step of "
                             f"{list(self.theta)} degrees (image columns span tan(phi) {lo:.3f} .. {hi:.3f}; "
                             f"baseline {self.baseline:g})")

    # -- the grid ---------------------------------------------------------------------------
    @property
    def rows(self) -> int:
        return self.steps

    @property
    def cols(self) -> int:
        return self.image_rows

    def angles(self) -> np.ndarray:
        """(steps,) float64 light-plane angles theta_k, degrees (equation 11.1)."""
        first, last = self.theta
        return first + (np.arange(self.steps) + 0.5) * (last - first) / self.steps

    @property
    def laser(self) -> np.ndarray:
        """(3,) float64: the mirror's axis at the camera's middle row, sensor frame."""
        return np.array([self.baseline, 0.0, self.offset])

    def directions(self) -> np.ndarray:
        raise InputError("a triangulation sensor's beams depend on what it sees: scan it (Scene.scan_sensor) "
                         "to get a range image of camera rays")

    def angular_step(self) -> float:
        return max(self.aspect_ratio_x, self.aspect_ratio_y) / self.focal_length

    def camera(self):
        """The camera alone, as a :class:`~crossview.sensors.PinholeDevice` (fx = f / pitch)."""
        from .devices import PinholeDevice

        return PinholeDevice(self.image_rows, self.image_cols, self.focal_length / self.aspect_ratio_x,
                             self.focal_length / self.aspect_ratio_y, self.cx, self.cy)

    def to_dict(self) -> dict:
        d = {"type": self.type}
        for k in self.__dataclass_fields__:
            v = getattr(self, k)
            d[k] = list(v) if isinstance(v, tuple) else v
        return d


# -- the equations (docs/triangulation.md) ---------------------------------------------------
def stripe_angle(dev: TriangulationDevice, step):
    """theta_k, radians, of mirror step(s) ``step`` (equation 11.1; fractional steps allowed)."""
    first, last = dev.theta
    return np.radians(first + (np.asarray(step, np.float64) + 0.5) * (last - first) / dev.steps)


def image_plane(dev: TriangulationDevice, col, row):
    """(x_plane, y_plane), units: where image position (col, row) lies on the image plane
    (equations 11.2-11.3; pixel centres at whole numbers)."""
    return ((np.asarray(col, np.float64) - dev.cx) * dev.aspect_ratio_x,
            (np.asarray(row, np.float64) - dev.cy) * dev.aspect_ratio_y)


def column_angle(dev: TriangulationDevice, x_plane):
    """phi, radians: the angle in the x-z plane between the optical axis and the camera ray
    through x_plane (equation 11.4)."""
    return np.arctan2(np.asarray(x_plane, np.float64), dev.focal_length)


def stripe_range(dev: TriangulationDevice, theta_deg, phi):
    """S, units: distance in the x-z plane from the optical centre to the lit point, by the law
    of sines in the triangle camera - laser - point (equation 11.8):
    ``S = (B cos theta + b sin theta) / sin(theta + phi)``; NaN where the rays do not meet in
    front of the camera."""
    th = np.radians(np.asarray(theta_deg, np.float64))
    phi = np.asarray(phi, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        S = (dev.baseline * np.cos(th) + dev.offset * np.sin(th)) / np.sin(th + phi)
    return np.where(S > 0, S, np.nan)


def triangulate(dev: TriangulationDevice, step, col, row) -> np.ndarray:
    """(..., 3) float64 sensor-frame points of the stripe seen at image position (col, row)
    while the mirror is at ``step``: equations 11.1-11.8, then x = S sin phi, z = S cos phi,
    y = z y_plane / f. NaN where the camera ray and the light plane do not meet in front.

    Parameters
    ----------
    dev : TriangulationDevice
    step, col, row : float or array, broadcast together
        Mirror step (fractional steps allowed), the stripe's column at sub-pixel precision
        and the camera row, pixels (pixel centres at whole numbers).

    Returns
    -------
    (..., 3) float64, units, sensor (camera) frame

    Examples
    --------
    >>> import crossview as cv
    >>> dev = cv.TriangulationDevice(steps=2, theta=(30, 50), baseline=100, focal_length=10,
    ...                              image_rows=3, image_cols=5, aspect_ratio_x=0.1, aspect_ratio_y=0.1)
    >>> p = cv.triangulate(dev, 0, 2, 1)  # theta = 35 deg, the optical axis: z = B / tan(35 deg)
    >>> round(float(p[2]), 3)
    142.815
    """
    x_plane, y_plane = image_plane(dev, col, row)
    phi = column_angle(dev, x_plane)
    S = stripe_range(dev, np.degrees(stripe_angle(dev, step)), phi)
    z = S * np.cos(phi)
    return np.stack([S * np.sin(phi), z * y_plane / dev.focal_length, z], axis=-1)


def project(dev: TriangulationDevice, points) -> tuple[np.ndarray, np.ndarray]:
    """(col, row), pixels: where sensor-frame points appear in the camera's image (the inverse
    of equations 11.2-11.4 for a point in front of the camera)."""
    p = np.asarray(points, np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        col = dev.cx + dev.focal_length * p[..., 0] / p[..., 2] / dev.aspect_ratio_x
        row = dev.cy + dev.focal_length * p[..., 1] / p[..., 2] / dev.aspect_ratio_y
    return col, row
