"""The RangeImage value: one view's ranges with everything needed to interpret them."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..geometry import Pose
from ..errors import FileFormatError
from ..sensors.devices import DeviceModel, GridDevice, PinholeDevice
from ..sensors.noise import NoiseModel
from .io import read_npz, write_npz, write_ply_grid, write_png16

__all__ = ["RangeImage", "FRAMES", "load_view", "save_view", "view_from_npz"]

FRAMES = ("device", "model")


class RangeImage:
    """One range image: a (rows, cols) grid of ranges from one sensor location.

    Parameters
    ----------
    ranges : (H, W) float32, ``units``; NaN = no return
        Range along each pixel's beam, from the device origin.
    device : DeviceModel
        Beam model; its shape must equal ``ranges.shape``.
    pose : Pose
        Device frame to modeling frame, ``X = R x + t``.
    units : str
        Length unit of ranges and pose translation (e.g. "mm").
    name : str
        Sensor name.
    noise : NoiseModel or None
        The noise the image was simulated with (None: noise-free or unknown).
    max_range : float, ``units``
    object_ids : (H, W) int16 or None
        Index into ``object_names`` of the object hit, -1 = none (simulations only).
    incidence : (H, W) float32 or None, radians
        Angle between beam and surface normal (simulations only).
    object_names : tuple of str
    reasons : (H, W) uint8 or None
        Why each pixel has or lacks a return, as a code into ``reason_names`` (simulated
        triangulation sensors: laser shadow, camera occlusion, ...; docs/triangulation.md).
    reason_names : tuple of str
        The names of the codes in ``reasons``.

    Notes
    -----
    The arrays are made read-only: a RangeImage is a value. Pixel (i, j) is row
    i, column j; see docs/conventions.md for the device frame.

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> ranges = np.full((2, 3), 100.0, np.float32)
    >>> view = cv.RangeImage(ranges, cv.SphericalDevice(2, 3, (-1, 1), (-1, 1)), cv.Pose.identity())
    >>> view.points("device").shape, bool(view.valid.all())
    ((2, 3, 3), True)
    """

    __slots__ = ("ranges", "device", "pose", "units", "name", "noise", "max_range",
                 "object_ids", "incidence", "object_names", "reasons", "reason_names")

    def __init__(self, ranges, device: DeviceModel, pose: Pose, units: str = "mm", name: str = "view",
                 noise: NoiseModel | None = None, max_range: float = math.inf,
                 object_ids=None, incidence=None, object_names=(), reasons=None, reason_names=()):
        r = np.asarray(ranges)
        if r.ndim != 2:
            raise InputError(f"ranges: expected a 2-D array, got shape {r.shape}")
        if not isinstance(device, DeviceModel):
            raise InputError(f"device: expected a DeviceModel, got {type(device).__name__}")
        if r.shape != device.shape:
            raise InputError(f"ranges: shape {r.shape} differs from the device grid {device.shape}")
        if not isinstance(pose, Pose):
            raise InputError(f"pose: expected a Pose, got {type(pose).__name__}")
        if not isinstance(units, str) or not units:
            raise InputError(f"units: expected a unit name such as 'mm', got {units!r}")
        # a copy of its own, checked and frozen: the caller's array stays the caller's (it could
        # be made writable again and changed after the check)
        r = np.array(r, dtype=np.float32, order="C")
        # min/max propagate NaN, fmin/fmax skip it: one pass each, no temporaries.
        lo, hi = np.fmin.reduce(r, axis=None), np.fmax.reduce(r, axis=None)
        if (np.isfinite(lo) and lo <= 0) or np.isinf(lo) or np.isinf(hi):
            raise InputError("ranges: must be positive and finite, or NaN for no return")
        r.setflags(write=False)
        self.ranges = r
        self.device = device
        self.pose = pose
        self.units = units
        self.name = str(name)
        self.noise = noise
        self.max_range = float(max_range)
        self.object_ids = self._channel(object_ids, np.int16, "object_ids")
        self.incidence = self._channel(incidence, np.float32, "incidence")
        self.object_names = tuple(str(n) for n in object_names)
        self.reason_names = tuple(str(n) for n in reason_names)
        self.reasons = self._channel(reasons, np.uint8, "reasons")
        if self.reasons is not None and self.reasons.size and int(self.reasons.max()) >= len(self.reason_names):
            raise InputError(f"reasons: code {int(self.reasons.max())} has no name (reason_names has "
                             f"{len(self.reason_names)})")

    def _channel(self, a, dtype, name):
        if a is None:
            return None
        a = np.array(a, dtype=dtype, order="C")
        if a.shape != self.ranges.shape:
            raise InputError(f"{name}: shape {a.shape} differs from ranges {self.ranges.shape}")
        a.setflags(write=False)
        return a

    # -- geometry -------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.ranges.shape

    @property
    def valid(self) -> np.ndarray:
        """(H, W) bool: True where there is a return."""
        return np.isfinite(self.ranges)

    def directions(self, frame: str = "device") -> np.ndarray:
        """(H, W, 3) float64 unit beam directions in ``frame`` ("device" or "model")."""
        _check_frame(frame)
        d = self.device.directions()
        return d if frame == "device" else d @ self.pose.rotation.T

    def points(self, frame: str = "device") -> np.ndarray:
        """(H, W, 3) float64 points in ``frame``, ``units``; NaN where there is no return."""
        _check_frame(frame)
        p = self.device.directions() * self.ranges[..., None].astype(np.float64)
        return p if frame == "device" else self.pose.apply(p)

    def depth(self) -> np.ndarray:
        """(H, W) float32 z-depth (distance along the boresight), ``units``; NaN = no return."""
        if isinstance(self.device, PinholeDevice):
            f = self.device.depth_factor()
        else:
            f = self.device.directions()[..., 2]
        return (self.ranges * f).astype(np.float32)

    @classmethod
    def from_depth(cls, depth, fx: float, fy: float, cx: float, cy: float, pose: Pose | None = None, *,
                   depth_scale: float = 1.0, units: str = "mm", name: str = "depth") -> "RangeImage":
        """A range image from a depth camera's z-depth array and its intrinsics, no file needed.

        Parameters
        ----------
        depth : (H, W) array of numbers
            Depth along the optical axis, ``depth_scale`` units per count (a 16-bit sensor's
            counts, or float depths with the default scale 1); 0, negative or NaN = no return.
        fx, fy, cx, cy : float, pixels
            Pinhole intrinsics, OpenCV's convention: pixel (i, j) lies at (u, v) = (j, i), x
            right, y down, z forward.
        pose : Pose, optional
            Camera frame to modeling frame (``X = R x + t``); default identity.
        depth_scale : float, optional
            Units per count.
        units : str, optional
        name : str, optional

        Returns
        -------
        RangeImage
            On a :class:`~crossview.sensors.PinholeDevice`; ranges along each beam, float32.

        Examples
        --------
        >>> import numpy as np, crossview as cv
        >>> v = cv.RangeImage.from_depth(np.full((4, 6), 500.0), fx=300, fy=300, cx=2.5, cy=1.5)
        >>> v.ranges.shape, float(v.depth()[1, 2])
        ((4, 6), 500.0)
        """
        d = np.asarray(depth)
        if d.ndim != 2 or d.dtype.kind not in "uif":
            raise InputError(f"depth: expected an (H, W) array of numbers, got {d.dtype} {d.shape}")
        scale = float(depth_scale)
        if not (math.isfinite(scale) and scale > 0):
            raise InputError(f"depth_scale: must be a positive number, got {depth_scale!r}")
        z = d.astype(np.float64) * scale
        z[~(z > 0)] = np.nan
        device = PinholeDevice(d.shape[0], d.shape[1], fx, fy, cx, cy)
        ranges = (z / device.depth_factor()).astype(np.float32)
        return cls(ranges, device, Pose.identity() if pose is None else pose, units=units, name=name)

    @classmethod
    def from_points(cls, points, pose: Pose, units: str = "mm", name: str = "view", viewpoint=None,
                    **kw) -> "RangeImage":
        """A range image from an organized (H, W, 3) grid of scanner-frame points (NaN = no point):
        another tool's structured scan, a depth camera's vertex map, a laser scanner's grid.

        Parameters
        ----------
        points : (H, W, 3) float, ``units``, scanner frame
            NaN (or all zero, as some tools write) = no point.
        pose : Pose
            Scanner frame to modeling frame.
        units, name : str, optional
        viewpoint : (3,) float, optional
            Where the beams start, in the scanner frame (default its origin).
        **kw
            ``noise``, ``max_range``, ``object_ids``, ``incidence``, ``object_names``, as
            :class:`RangeImage` takes them.

        Notes
        -----
        The device is a :class:`~crossview.sensors.GridDevice`: each pixel's beam is the
        direction from the ``viewpoint`` (default: the frame's origin) to its point, and its
        range the distance between them. A viewpoint other than the origin (for a scanner
        whose frame is not centred on it) moves the device origin there; the returned pose
        accounts for it, so modeling-frame points are unchanged.
        """
        p = np.array(points, dtype=np.float64)
        if p.ndim == 3 and p.shape[-1] == 3:
            p[np.all(p == 0, axis=-1)] = np.nan  # (Open3D's and others' "no point")
        if viewpoint is not None:
            o = np.asarray(viewpoint, dtype=np.float64).reshape(3)
            p = p - o
            pose = pose.compose(Pose(np.eye(3), o))
        device, ranges = GridDevice.from_points(p)
        return cls(ranges, device, pose, units=units, name=name, **kw)

    @classmethod
    def from_open3d(cls, image, intrinsic=None, extrinsic=None, *, depth_scale: float = 1000.0,
                    units: str = "m", name: str = "open3d") -> "RangeImage":
        """A range image from Open3D data, without a file (Open3D stays optional).

        Parameters
        ----------
        image : open3d.geometry.Image or open3d.t.geometry.Image
            A depth image (one channel: counts, ``depth_scale`` per metre as Open3D counts them,
            or float metres with ``depth_scale=1``), with ``intrinsic``; or an organized point
            cloud's vertex map (three channels, metres, camera frame, as
            ``open3d.t.geometry.PointCloud.create_vertex_map`` or a depth image's
            ``create_vertex_map`` give it; zeros = no point).
        intrinsic : open3d.camera.PinholeCameraIntrinsic or (3, 3) array, optional
            The camera matrix (needed for a depth image).
        extrinsic : (4, 4) array, optional
            Open3D's extrinsic: world to camera. Default identity.
        depth_scale : float, optional
            Counts per metre (Open3D's meaning: 1000 for millimetre counts).
        units : str, optional
            Length unit of the result: "m" (Open3D's), or "mm" to scale to millimetres.

        Returns
        -------
        RangeImage
            A depth image on a :class:`~crossview.sensors.PinholeDevice`, a vertex map on a
            :class:`~crossview.sensors.GridDevice`; the pose is the extrinsic's inverse.
        """
        factor = {"m": 1.0, "mm": 1000.0}.get(units)
        if factor is None:
            raise InputError(f"units: {units!r}; from_open3d gives 'm' (Open3D's) or 'mm'")
        if hasattr(image, "as_tensor"):  # open3d.t.geometry.Image
            image = image.as_tensor().numpy()
        a = np.asarray(image)
        if a.ndim == 3 and a.shape[-1] == 1:
            a = a[..., 0]
        E = np.eye(4) if extrinsic is None else np.asarray(extrinsic, dtype=np.float64)
        if E.shape != (4, 4):
            raise InputError(f"extrinsic: expected a 4 x 4 matrix (world to camera), got shape {E.shape}")
        R = E[:3, :3].T
        pose = Pose(R, -R @ E[:3, 3] * factor)
        if a.ndim == 3 and a.shape[-1] == 3:
            return cls.from_points(a.astype(np.float64) * factor, pose, units=units, name=name)
        if a.ndim != 2:
            raise InputError(f"image: expected a depth image (H, W) or a vertex map (H, W, 3), got shape {a.shape}")
        if intrinsic is None:
            raise InputError("intrinsic: a depth image needs the camera's intrinsics")
        K = np.asarray(getattr(intrinsic, "intrinsic_matrix", intrinsic), dtype=np.float64)
        if K.shape != (3, 3):
            raise InputError(f"intrinsic: expected a 3 x 3 camera matrix, got shape {K.shape}")
        if not (math.isfinite(float(depth_scale)) and depth_scale > 0):
            raise InputError(f"depth_scale: must be a positive number of counts per metre, got {depth_scale!r}")
        return cls.from_depth(a, K[0, 0], K[1, 1], K[0, 2], K[1, 2], pose, depth_scale=factor / float(depth_scale),
                              units=units, name=name)

    def with_ranges(self, ranges) -> "RangeImage":
        """A copy with other ranges (same device, pose and metadata)."""
        return RangeImage(ranges, self.device, self.pose, self.units, self.name, self.noise, self.max_range,
                          self.object_ids, self.incidence, self.object_names, self.reasons, self.reason_names)

    # -- files ----------------------------------------------------------------
    def save(self, path) -> None:
        """Write the crossview range-image file (.npz; see docs/file-formats.md)."""
        write_npz(self, path)

    def to_ply(self, path, frame: str = "device") -> None:
        """Write a PLY point cloud that keeps the grid (Stanford ``range_grid``)."""
        write_ply_grid(self, path, frame=frame)

    def to_png(self, path, quantity: str = "range", scale: float | None = None) -> float:
        """Write a 16-bit PNG of range or z-depth; returns the units per count used."""
        return write_png16(self, path, quantity=quantity, scale=scale)

    def __eq__(self, other):
        if not isinstance(other, RangeImage):
            return NotImplemented
        def same(a, b):
            if a is None or b is None:
                return a is b
            return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
        return (same(self.ranges, other.ranges) and self.device == other.device and self.pose == other.pose
                and self.units == other.units and self.name == other.name and self.noise == other.noise
                and self.max_range == other.max_range and same(self.object_ids, other.object_ids)
                and same(self.incidence, other.incidence) and self.object_names == other.object_names
                and same(self.reasons, other.reasons) and self.reason_names == other.reason_names)

    __hash__ = None

    def __repr__(self):
        return (f"<RangeImage {self.name!r} {self.device.type} {self.shape[0]}x{self.shape[1]}, "
                f"{int(self.valid.sum())} returns, {self.units}>")


def _check_frame(frame):
    if frame not in FRAMES:
        raise InputError(f"frame: {frame!r} is not one of {', '.join(FRAMES)}")


def save_view(view: RangeImage, path) -> None:
    """Save ``view`` losslessly to ``path`` (a crossview .npz range-image file)."""
    if not isinstance(view, RangeImage):
        raise InputError(f"save_view: expected a RangeImage, got {type(view).__name__}")
    write_npz(view, path)


def load_view(path) -> RangeImage:
    """Read a crossview range-image file written by :meth:`RangeImage.save`.

    Raises
    ------
    FileFormatError
        The file is missing, truncated, not a crossview range image, or of a
        newer version; the message names the file and what is wrong.

    Examples
    --------
    >>> import os, tempfile, numpy as np, crossview as cv
    >>> view = cv.RangeImage(np.full((2, 3), 100.0, np.float32), cv.SphericalDevice(2, 3, (-1, 1), (-1, 1)),
    ...                      cv.Pose.identity(), name="v")
    >>> path = os.path.join(tempfile.mkdtemp(), "v.npz")
    >>> view.save(path)
    >>> cv.load_view(path) == view  # lossless
    True
    """
    from pathlib import Path

    p = Path(path)
    if not p.is_file():
        raise FileFormatError(f"{p}: range-image file not found")
    return view_from_npz(p, p)


def view_from_npz(source, name) -> RangeImage:
    """A range image from a range-image file's bytes (a path or a file object); ``name`` names
    it in errors."""
    try:
        return RangeImage(**read_npz(source, name))
    except InputError as exc:
        if isinstance(exc, FileFormatError):
            raise
        raise FileFormatError(f"{name}: {exc}") from None
