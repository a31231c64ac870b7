"""Device models: the beam of every pixel in the device Cartesian frame.

A device model knows the grid (rows x cols) and, for each pixel, the unit
direction of its beam from the device origin. Range r along the beam of pixel
(i, j) is the device point ``r * directions[i, j]``.

Conventions (written once, in docs/conventions.md, and tested):

- Device frame: right-handed, z along the boresight, x towards increasing
  image column (image right), y towards increasing image row (image down).
- Pixel (i, j) is row i, column j; (0, 0) is the top-left of the image.
- Samples sit at pixel centres: the field of view spans the outer edges of the
  edge pixels, never the edge pixels' centres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np

from ..errors import InputError
from ..limits import MAX_PIXELS
from ._cones import neighbour_chords, tile_cones, unit_directions

__all__ = ["DeviceModel", "SphericalDevice", "PinholeDevice", "GridDevice", "device_from_dict", "DEVICE_TYPES"]


def _grid_size(rows, cols):
    for key, v in (("rows", rows), ("cols", cols)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v <= 0:
            raise InputError(f"{key}: must be a positive integer, got {v!r}")
    check_pixels(int(rows), int(cols))
    return int(rows), int(cols)


def check_pixels(rows: int, cols: int, what: str = "rows x cols") -> None:
    """Refuse a grid of more than :data:`crossview.limits.MAX_PIXELS` pixels, before any array is made."""
    if rows * cols > MAX_PIXELS:
        raise InputError(f"{what}: {rows} x {cols} = {rows * cols:,} pixels, more than the {MAX_PIXELS:,} "
                         f"a range image may have (docs/cli.md, limits)")


def _chord_angles(chords: np.ndarray) -> np.ndarray:
    """Chords between unit vectors -> the angles between them, float32."""
    return (2 * np.arcsin(np.clip(chords / 2, 0, 1))).astype(np.float32)


class DeviceModel:
    """Base of all device models: a rows x cols grid of beams."""

    type: ClassVar[str] = ""
    #: Steepest incidence (degrees) at which two neighbouring samples still count as one
    #: surface, unless the user says otherwise (docs/sections.md, "Jump edges"): a sensor
    #: model's beams are exact at any incidence short of grazing.
    max_incidence: ClassVar[float] = 85.0
    rows: int
    cols: int

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    def directions(self) -> np.ndarray:
        """(rows, cols, 3) float64 unit beam directions, device frame (read-only, cached)."""
        raise NotImplementedError

    def directions_at(self, rows, cols) -> np.ndarray:
        """(len(rows), len(cols), 3) float64: the beams of the given rows and columns (int
        arrays), the same values as ``directions()[np.ix_(rows, cols)]`` (a model of beams in
        closed form computes them without the whole grid)."""
        return np.asarray(self.directions(), np.float64)[np.ix_(np.asarray(rows, np.int64), np.asarray(cols, np.int64))]

    def components_f32(self) -> tuple:
        """The beams' x, y and z components, three (rows, cols) float32 arrays (each the
        float32 nearest its float64 direction component)."""
        d = self.directions()
        return tuple(np.ascontiguousarray(d[..., a], dtype=np.float32) for a in range(3))

    def spread_beyond(self, cos_min: float) -> bool:
        """True when some beam surely makes an angle wider than ``arccos(cos_min)`` with the
        beams' mean direction (known without the whole grid of beams); False when that is not
        known so."""
        return False

    def angular_step(self) -> float:
        """Nominal angle between neighbouring beams, radians (the larger of the two axes)."""
        raise NotImplementedError

    def neighbour_angles(self) -> tuple[np.ndarray, np.ndarray]:
        """The angle between each beam and its neighbour along its row and down its column.

        Returns
        -------
        along_rows : (rows, cols - 1) float32, radians
        down_columns : (rows - 1, cols) float32, radians
            ``2 arcsin(|d1 - d2| / 2)`` of the two unit directions; NaN where a beam has none.
        """
        along, down = neighbour_chords(np.ascontiguousarray(self.directions(), np.float64))
        return _chord_angles(along), _chord_angles(down)

    def to_dict(self) -> dict:
        raise NotImplementedError

    def beam_cones(self, tile: int, overlap: int = 0):
        """Cones holding the beams of each tile of pixels: per tile of ``tile`` x ``tile`` pixels
        (and ``overlap`` more rows and columns past it, clipped at the grid's edge), the unit
        mean direction of its beams and the largest angle (radians) of one from it.

        Returns (axes (TH, TW, 3) float64, angles (TH, TW) float64), read-only, cached on the
        device (the r-buffer culls beams with them, the extraction finds the pixels near a plane
        with them). Beams without a direction (a grid's empty cells) are left out; a tile of none
        has a NaN axis and angle.
        """
        cache = self.__dict__.setdefault("_cones", {})  # (frozen dataclasses too: not a field)
        key = (int(tile), int(overlap))
        if key not in cache:
            # (a numba pass over the tiles: numpy's sliding windows with an overlap copied every
            # tile's beams, 0.85 s for a 4 Mpx scanner's first scan against 0.02 s)
            axes, angles = self._tile_cones(*key)
            axes.setflags(write=False)
            angles.setflags(write=False)
            cache[key] = axes, angles
        return cache[key]

    def _tile_cones(self, tile: int, overlap: int):
        return tile_cones(np.ascontiguousarray(self.directions(), np.float64), tile, overlap)


@dataclass(frozen=True)
class SphericalDevice(DeviceModel):
    """Time-of-flight scanner with a polygon (beta) and a nodding (alpha) mirror.

    Parameters
    ----------
    rows, cols : int
        Image size; rows follow alpha, columns follow beta.
    alpha : (2,) float, degrees
        Vertical field [alpha_first, alpha_last] of the nodding mirror; row i
        samples ``alpha_first + (i + 0.5) * (alpha_last - alpha_first) / rows``.
    beta : (2,) float, degrees
        Horizontal field of the polygon mirror, within [-180, 180] (a terrestrial scanner's
        full turn: -180 to 180, its first and last columns then neighbours on the scene but
        not in the image); column j samples
        ``beta_first + (j + 0.5) * (beta_last - beta_first) / cols``.

    Notes
    -----
    The device point of a return at range r is (the seed's equations 11.9-11.11)
    ``x = r sin(beta) cos(alpha)``, ``y = r sin(alpha)``, ``z = r cos(beta) cos(alpha)``.
    With ``alpha_first < alpha_last`` the rows run towards +y (down the image);
    with ``beta_first < beta_last`` the columns run towards +x (right).

    Examples
    --------
    >>> import crossview as cv
    >>> dev = cv.SphericalDevice(3, 5, (-10, 10), (-20, 20))  # rows over alpha, columns over beta, degrees
    >>> dev.directions().shape, bool(abs(dev.directions()[1, 2, 2] - 1) < 1e-12)  # the centre looks along z
    ((3, 5, 3), True)
    """

    rows: int
    cols: int
    alpha: tuple[float, float]
    beta: tuple[float, float]
    type = "spherical"

    def __post_init__(self):
        _grid_size(self.rows, self.cols)
        for key in ("alpha", "beta"):
            v = getattr(self, key)
            try:
                a = tuple(float(x) for x in v)
            except (TypeError, ValueError):
                raise InputError(f"{key}: expected [first, last] in degrees, got {v!r}") from None
            if len(a) != 2 or not all(math.isfinite(x) for x in a):
                raise InputError(f"{key}: expected [first, last] in degrees, got {v!r}")
            if a[0] == a[1]:
                raise InputError(f"{key}: first and last must differ, got {list(a)}")
            # (alpha at +-90 degrees is a pole, where a row's beams all meet; beta may go round a
            # terrestrial scanner's full turn)
            if key == "alpha" and max(abs(a[0]), abs(a[1])) >= 90.0:
                raise InputError(f"{key}: angles must lie strictly between -90 and 90 degrees, got {list(a)}")
            if key == "beta" and max(abs(a[0]), abs(a[1])) > 180.0:
                raise InputError(f"{key}: angles must lie between -180 and 180 degrees, got {list(a)}")
            object.__setattr__(self, key, a)

    @cached_property
    def alphas(self) -> np.ndarray:
        """(rows,) float64, radians: the nodding angle of each row."""
        a0, a1 = np.radians(self.alpha)
        return a0 + (np.arange(self.rows) + 0.5) * (a1 - a0) / self.rows

    @cached_property
    def betas(self) -> np.ndarray:
        """(cols,) float64, radians: the polygon angle of each column."""
        b0, b1 = np.radians(self.beta)
        return b0 + (np.arange(self.cols) + 0.5) * (b1 - b0) / self.cols

    @cached_property
    def _trig(self) -> tuple:
        """(cos alpha, sin alpha) per row and (cos beta, sin beta) per column, float64."""
        return np.cos(self.alphas), np.sin(self.alphas), np.cos(self.betas), np.sin(self.betas)

    @cached_property
    def _directions(self) -> np.ndarray:
        d = self.directions_at(np.arange(self.rows), np.arange(self.cols))
        d.setflags(write=False)
        return d

    def directions(self) -> np.ndarray:
        return self._directions

    # A 4 Mpx scanner's (H, W, 3) float64 beams are 100 MB of fresh pages (a first scan's
    # largest cost, and a worker's largest array): what the extraction and the carving need of
    # them is made from the rows' and columns' angles instead, the same values.

    def directions_at(self, rows, cols) -> np.ndarray:
        ca, sa, cb, sb = self._trig
        rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
        c, s = ca[rows][:, None], sa[rows][:, None]
        d = np.empty((len(rows), len(cols), 3))
        np.multiply(sb[cols][None, :], c, out=d[..., 0])  # (into place: no grid-sized temporaries)
        d[..., 1] = s
        np.multiply(cb[cols][None, :], c, out=d[..., 2])
        return d

    def components_f32(self) -> tuple:
        ca, sa, cb, sb = self._trig
        out = tuple(np.empty((self.rows, self.cols), np.float32) for _ in range(3))
        k = max(1, (1 << 16) // self.cols)  # (a few rows at a time: the products stay in cache)
        for i in range(0, self.rows, k):
            c = ca[i:i + k, None]
            np.multiply(sb[None, :], c, out=out[0][i:i + k], casting="same_kind")
            out[1][i:i + k] = sa[i:i + k, None]
            np.multiply(cb[None, :], c, out=out[2][i:i + k], casting="same_kind")
        return out

    def spread_beyond(self, cos_min: float) -> bool:
        ca, sa, cb, sb = self._trig
        step = abs(math.radians(self.beta[1] - self.beta[0])) / self.cols
        if abs(self.beta[1] - self.beta[0]) >= 360.0 - 1e-9 and self.cols >= 2:
            # A full turn: each beam has one within a column's step of its opposite in its row,
            # d . m + d' . m = 2 sin(a) m1 for any unit m, so some beam's cosine to the mean
            # is at most the least |sin(a)| (plus the step), whatever the mean.
            return float(np.min(np.abs(sa))) + 2 * step < cos_min - 1e-6
        # The mean beam in closed form (the grid's mean of products of row and column terms is
        # the product of their means), and the least cosine to it: min over rows of
        # sin(a) m1 + cos(a) min over columns of (sin(b) m0 + cos(b) m2), cos(a) > 0.
        m = np.array([sb.mean() * ca.mean(), sa.mean(), cb.mean() * ca.mean()])
        norm = float(np.linalg.norm(m))
        if not norm > 1e-3:  # (a mean that small points where its rounding says)
            return False
        m /= norm
        least = float(np.min(sa * m[1] + ca * float(np.min(sb * m[0] + cb * m[2]))))
        return least < cos_min - 1e-6  # (a margin far beyond the two means' rounding)

    def _tile_cones(self, tile: int, overlap: int):
        # a band of tile rows at a time: the same beams, summed in the same order
        TH, TW = -(-self.rows // tile), -(-self.cols // tile)
        axes, angles = np.empty((TH, TW, 3)), np.empty((TH, TW))
        cols = np.arange(self.cols)
        for a in range(TH):
            i0, i1 = a * tile, min(a * tile + tile + overlap, self.rows)
            ax, an = tile_cones(self.directions_at(np.arange(i0, i1), cols), tile, overlap)
            axes[a], angles[a] = ax[0], an[0]
        return axes, angles

    def neighbour_angles(self) -> tuple[np.ndarray, np.ndarray]:
        # In closed form (the same float32 values as from the directions, 36x sooner on a
        # 4 Mpx scanner: tests/test_frames.py): neighbours along a row share alpha, and their
        # chord is cos(alpha) 2 sin(dbeta / 2); down a column they share beta, the chord
        # 2 sin(dalpha / 2).
        ca = np.cos(self.alphas)[:, None]
        half = np.abs(np.sin(np.diff(self.betas) / 2))[None, :]
        along = np.empty((self.rows, self.cols - 1), np.float32)
        # (a few rows at a time, in place: the grid-sized float64 temporaries were half the time)
        k = max(1, (1 << 16) // max(self.cols, 1))
        for i in range(0, self.rows, k):
            x = ca[i:i + k] * half
            np.clip(x, 0, 1, out=x)
            np.arcsin(x, out=x)
            x *= 2
            along[i:i + k] = x
        down = 2 * np.arcsin(np.clip(np.abs(np.sin(np.diff(self.alphas) / 2)), 0, 1))
        return along, np.broadcast_to(down[:, None], (self.rows - 1, self.cols)).astype(np.float32)

    def angular_step(self) -> float:
        return float(max(abs(np.radians(self.alpha[1] - self.alpha[0])) / self.rows,
                         abs(np.radians(self.beta[1] - self.beta[0])) / self.cols))

    def to_dict(self) -> dict:
        return {"type": self.type, "rows": self.rows, "cols": self.cols,
                "alpha": list(self.alpha), "beta": list(self.beta)}


@dataclass(frozen=True)
class PinholeDevice(DeviceModel):
    """Depth camera: a pinhole with intrinsics in pixels.

    Parameters
    ----------
    rows, cols : int
    fx, fy : float, pixels
        Focal lengths.
    cx, cy : float, pixels
        Principal point, in the convention that pixel (i, j) has its centre at
        image coordinates (u, v) = (j, i) (OpenCV's).

    Notes
    -----
    The beam of pixel (i, j) points along ((j - cx) / fx, (i - cy) / fy, 1),
    normalised. Ranges are along that beam; :meth:`depth_factor` converts them
    to z-depth (``depth = range * factor``). Use :meth:`from_fov` to give a
    field of view instead of focal lengths.

    Examples
    --------
    >>> import crossview as cv
    >>> cam = cv.PinholeDevice(4, 6, fx=300, fy=300, cx=2.5, cy=1.5)
    >>> d = cam.directions()[1, 2]
    >>> bool(abs(d[0] / d[2] - (2 - 2.5) / 300) < 1e-12)  # pixel (i, j) = (1, 2): x/z = (j - cx) / fx
    True
    """

    rows: int
    cols: int
    fx: float
    fy: float
    cx: float
    cy: float
    type = "pinhole"

    def __post_init__(self):
        _grid_size(self.rows, self.cols)
        for key in ("fx", "fy", "cx", "cy"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not math.isfinite(v):
                raise InputError(f"{key}: expected a finite number, got {v!r}")
            object.__setattr__(self, key, float(v))
        if self.fx <= 0 or self.fy <= 0:
            raise InputError(f"fx, fy: focal lengths must be positive, got {self.fx}, {self.fy}")

    @classmethod
    def from_fov(cls, rows: int, cols: int, fov_x: float, fov_y: float | None = None) -> "PinholeDevice":
        """Centred pinhole whose field spans ``fov_x`` (and ``fov_y``) degrees edge to edge.

        Without ``fov_y`` the pixels are square (fy = fx).
        """
        rows, cols = _grid_size(rows, cols)
        for key, v in (("fov_x", fov_x), ("fov_y", fov_y)):
            if v is not None and not (0 < v < 180):
                raise InputError(f"{key}: must lie strictly between 0 and 180 degrees, got {v!r}")
        fx = 0.5 * cols / math.tan(math.radians(fov_x) / 2)
        fy = fx if fov_y is None else 0.5 * rows / math.tan(math.radians(fov_y) / 2)
        return cls(rows, cols, fx, fy, (cols - 1) / 2.0, (rows - 1) / 2.0)

    @cached_property
    def _directions(self) -> np.ndarray:
        j = (np.arange(self.cols) - self.cx) / self.fx
        i = (np.arange(self.rows) - self.cy) / self.fy
        d = np.empty((self.rows, self.cols, 3))
        d[..., 0] = j[None, :]
        d[..., 1] = i[:, None]
        d[..., 2] = 1.0
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        d.setflags(write=False)
        return d

    def directions(self) -> np.ndarray:
        return self._directions

    def depth_factor(self) -> np.ndarray:
        """(rows, cols) float64: z-depth per unit range along each beam."""
        return self._directions[..., 2]

    def angular_step(self) -> float:
        return float(1.0 / min(self.fx, self.fy))

    def to_dict(self) -> dict:
        return {"type": self.type, "rows": self.rows, "cols": self.cols,
                "fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy}


class GridDevice(DeviceModel):
    """An organized grid of points from a real scanner: no beam model, a direction per pixel.

    Parameters
    ----------
    directions : (H, W, 3) float, device frame
        Unit direction of each pixel's beam (normalised here, then kept to float32
        precision, 6e-8 rad, as range-image files store them); NaN where the scanner
        gave no point, so no direction is known.

    Notes
    -----
    Build one with :meth:`from_points` from the scanner's (H, W, 3) points: a
    pixel's direction is its point over its length, and its range the length.
    Equality is identity (two grids are the same device only if they are the
    same object).

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> points = np.array([[[0.0, 0.0, 100.0], [10.0, 0.0, 100.0]]])  # a 1 x 2 grid of scanner points
    >>> dev, ranges = cv.GridDevice.from_points(points)
    >>> dev.rows, dev.cols, [round(float(r), 3) for r in ranges[0]]
    (1, 2, [100.0, 100.499])
    """

    type = "grid"
    #: A measured grid: beyond about 75 degrees a real sample averages a footprint four or
    #: more sample spacings long, and its neighbours are no longer one measured surface.
    max_incidence = 75.0

    def __init__(self, directions):
        d = np.array(directions, dtype=np.float64)
        if d.ndim != 3 or d.shape[2] != 3 or d.shape[0] < 1 or d.shape[1] < 1:
            raise InputError(f"directions: expected an (H, W, 3) array, got shape {d.shape}")
        # Unit vectors to float32 precision stay as they are (a file's float32 directions read
        # back bit for bit); others are normalised. Then to float32 precision: 6e-8 rad, a
        # tenth of a micrometre at a metre, and half the bytes in a file.
        d = unit_directions(np.ascontiguousarray(d))
        d.setflags(write=False)
        self._d = d
        self._step = None
        self.rows, self.cols = d.shape[:2]

    @classmethod
    def from_points(cls, points):
        """(device, ranges) from (H, W, 3) device-frame points (NaN = no point)."""
        p = np.asarray(points, dtype=np.float64)
        if p.ndim != 3 or p.shape[2] != 3:
            raise InputError(f"points: expected an (H, W, 3) array, got shape {p.shape}")
        r = np.linalg.norm(p, axis=-1)
        r[~np.isfinite(r) | (r <= 0)] = np.nan
        return cls(p), r.astype(np.float32)

    def directions(self) -> np.ndarray:
        return self._d

    def neighbour_angles(self) -> tuple[np.ndarray, np.ndarray]:
        # (the chords once for both: the angles, and the step as their median, which an update
        # asks for after the extraction asked for the angles)
        chords = neighbour_chords(self._d)
        if self._step is None:
            self._step = _median_step(chords)
        return _chord_angles(chords[0]), _chord_angles(chords[1])

    def angular_step(self) -> float:
        if self._step is None:  # the median over the whole grid: once per device
            self._step = _median_step(neighbour_chords(self._d))
        return self._step

    def to_dict(self) -> dict:
        # The directions themselves travel as an array next to the metadata (see file-formats.md).
        return {"type": self.type, "rows": self.rows, "cols": self.cols}

    def __repr__(self):
        return f"GridDevice({self.rows} x {self.cols})"


def _median_step(chords) -> float:
    """The median of the finite chords between neighbouring beams (along rows, then down
    columns), 0 for none: a measured grid's angular step."""
    vals = np.concatenate([s[np.isfinite(s)].ravel() for s in chords])
    return float(np.median(vals)) if vals.size else 0.0


DEVICE_TYPES = {"spherical": SphericalDevice, "pinhole": PinholeDevice, "grid": GridDevice}


def device_from_dict(d: dict, directions=None) -> DeviceModel:
    """Rebuild a device model from :meth:`DeviceModel.to_dict` output (a grid also needs its directions)."""
    t = d.get("type")
    if t not in DEVICE_TYPES:
        raise InputError(f"device type: {t!r} is not one of {', '.join(DEVICE_TYPES)}")
    if t == "grid":
        if directions is None:
            raise InputError("device type grid: the per-pixel directions are missing")
        dev = GridDevice(directions)
        if (dev.rows, dev.cols) != (d.get("rows"), d.get("cols")):
            raise InputError(f"device grid: directions are {dev.rows} x {dev.cols}, metadata says "
                             f"{d.get('rows')} x {d.get('cols')}")
        return dev
    args = {k: v for k, v in d.items() if k != "type"}
    try:
        return DEVICE_TYPES[t](**args)
    except TypeError as exc:
        raise InputError(f"device ({t}): {exc}") from None
