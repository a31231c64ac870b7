"""Rigid poses: device Cartesian frame to modeling frame, ``X = R x + t``."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError

__all__ = ["Pose", "rotation_matrix", "look_at_rotation"]

#: How far R^T R may be from the identity before a rotation is called non-rigid.
#: Generous enough for rotations written with 6 decimals in a text file.
RIGID_TOLERANCE = 1e-5


def _vector3(value, name: str) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected 3 numbers, got {value!r}") from None
    if v.shape != (3,):
        raise InputError(f"{name}: expected 3 numbers, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise InputError(f"{name}: values must be finite, got {v.tolist()}")
    return v


@dataclass(frozen=True, eq=False)
class Pose:
    """A rigid motion taking device Cartesian coordinates to modeling coordinates.

    Parameters
    ----------
    rotation : (3, 3) float64
        Proper rotation R (orthonormal, det +1). Its columns are the device
        x, y, z axes written in the modeling frame.
    translation : (3,) float64, file units
        t, the device origin (the sensor position) in the modeling frame.

    Notes
    -----
    A device point x maps to the modeling frame as ``X = R @ x + t`` (the seed's
    equation 11.12). Both frames are right-handed.

    Examples
    --------
    >>> import crossview as cv
    >>> pose = cv.Pose(cv.rotation_matrix({"axis": [0, 0, 1], "angle": 90}), [10.0, 0.0, 0.0])
    >>> pose.apply([1.0, 0.0, 0.0]).round(9).tolist()  # X = R x + t
    [10.0, 1.0, 0.0]
    """

    rotation: np.ndarray
    translation: np.ndarray

    def __post_init__(self):
        # a copy of its own: a pose is a value, and the caller's array stays the caller's
        R = np.array(self.rotation, dtype=float)
        if R.shape != (3, 3) or not np.all(np.isfinite(R)):
            raise InputError(f"pose rotation: expected a finite 3x3 matrix, got {R.tolist()}")
        err = np.abs(R.T @ R - np.eye(3)).max()
        if err > RIGID_TOLERANCE or np.linalg.det(R) < 0:
            raise InputError(
                f"pose rotation: not a proper rotation (|R^T R - I| = {err:.3g}, det = {np.linalg.det(R):.6g})"
            )
        t = _vector3(self.translation, "pose translation").copy()
        R.setflags(write=False)
        t.setflags(write=False)
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "translation", t)

    @classmethod
    def identity(cls) -> "Pose":
        return cls(np.eye(3), np.zeros(3))

    @classmethod
    def from_matrix(cls, matrix) -> "Pose":
        """From a 4x4 homogeneous matrix whose last row is (0, 0, 0, 1)."""
        M = np.asarray(matrix, dtype=float)
        if M.shape != (4, 4) or not np.allclose(M[3], [0, 0, 0, 1]):
            raise InputError(f"pose matrix: expected a 4x4 rigid matrix, got {M.tolist()}")
        return cls(M[:3, :3], M[:3, 3])

    @property
    def matrix(self) -> np.ndarray:
        """(4, 4) float64 homogeneous matrix of X = R x + t."""
        M = np.eye(4)
        M[:3, :3] = self.rotation
        M[:3, 3] = self.translation
        return M

    def apply(self, points) -> np.ndarray:
        """Device points (..., 3) to modeling points (..., 3)."""
        p = np.asarray(points, dtype=float)
        return p @ self.rotation.T + self.translation

    def apply_inverse(self, points) -> np.ndarray:
        """Modeling points (..., 3) to device points (..., 3): x = R^T (X - t)."""
        p = np.asarray(points, dtype=float)
        return (p - self.translation) @ self.rotation

    def inverse(self) -> "Pose":
        return Pose(self.rotation.T, -self.rotation.T @ self.translation)

    def compose(self, other: "Pose") -> "Pose":
        """``self o other``: apply ``other`` first, then ``self``."""
        return Pose(self.rotation @ other.rotation, self.rotation @ other.translation + self.translation)

    def to_dict(self) -> dict:
        return {"rotation": self.rotation.tolist(), "translation": self.translation.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "Pose":
        return cls(np.asarray(d["rotation"], float), np.asarray(d["translation"], float))

    def __eq__(self, other):
        if not isinstance(other, Pose):
            return NotImplemented
        return np.array_equal(self.rotation, other.rotation) and np.array_equal(self.translation, other.translation)

    def __repr__(self):
        return f"Pose(rotation={self.rotation.tolist()}, translation={self.translation.tolist()})"


_EULER_ORDERS = ("xyz", "xzy", "yxz", "yzx", "zxy", "zyx", "XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


def rotation_matrix(spec, name: str = "rotation") -> np.ndarray:
    """A rotation matrix from a table, in degrees.

    Parameters
    ----------
    spec : dict
        Exactly one form:

        - ``{"axis": [ax, ay, az], "angle": deg}`` (axis-angle, right-hand rule);
        - ``{"euler": [a, b, c], "order": "xyz"}`` (degrees; lower-case order means
          extrinsic axes, upper-case intrinsic, as in scipy; default "xyz");
        - ``{"quaternion": [w, x, y, z]}`` (scalar first, normalised here);
        - ``{"matrix": [[...], [...], [...]]}`` (a proper rotation).
    name : str
        The key named in error messages.

    Returns
    -------
    (3, 3) float64

    Examples
    --------
    >>> import crossview as cv
    >>> R = cv.rotation_matrix({"euler": [0, 0, 90]})
    >>> (R @ [1, 0, 0]).round(9).tolist()
    [0.0, 1.0, 0.0]
    """
    if not isinstance(spec, dict):
        raise InputError(f"{name}: expected a table with axis/angle, euler, quaternion or matrix, got {spec!r}")
    forms = [k for k in ("axis", "euler", "quaternion", "matrix") if k in spec]
    allowed = {"axis": {"axis", "angle"}, "euler": {"euler", "order"}, "quaternion": {"quaternion"}, "matrix": {"matrix"}}
    if len(forms) != 1:
        raise InputError(f"{name}: give exactly one of axis (with angle), euler, quaternion, matrix; got keys {sorted(spec)}")
    form = forms[0]
    unknown = set(spec) - allowed[form]
    if unknown:
        raise InputError(f"{name}.{sorted(unknown)[0]}: unknown key for the {form} form (allowed: {sorted(allowed[form])})")
    if form == "axis":
        axis = _vector3(spec["axis"], f"{name}.axis")
        if "angle" not in spec:
            raise InputError(f"{name}.angle: missing (degrees)")
        angle = _number(spec["angle"], f"{name}.angle")
        n = np.linalg.norm(axis)
        if n == 0:
            raise InputError(f"{name}.axis: must not be zero")
        return Rotation.from_rotvec(axis / n * np.radians(angle)).as_matrix()
    if form == "euler":
        angles = _vector3(spec["euler"], f"{name}.euler")
        order = spec.get("order", "xyz")
        if order not in _EULER_ORDERS:
            raise InputError(f"{name}.order: {order!r} is not one of {', '.join(_EULER_ORDERS)}")
        return Rotation.from_euler(order, angles, degrees=True).as_matrix()
    if form == "quaternion":
        try:
            q = np.asarray(spec["quaternion"], dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{name}.quaternion: expected 4 numbers [w, x, y, z]") from None
        if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) == 0:
            raise InputError(f"{name}.quaternion: expected 4 finite numbers [w, x, y, z], not all zero")
        return Rotation.from_quat(q, scalar_first=True).as_matrix()
    M = np.asarray(spec["matrix"], dtype=float)
    Pose(M, np.zeros(3))  # validates
    return M


def _number(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name}: expected a number, got {value!r}")
    if not np.isfinite(value):
        raise InputError(f"{name}: must be finite, got {value!r}")
    return float(value)


def look_at_rotation(position, look_at, up) -> np.ndarray:
    """Device-to-model rotation of a sensor at ``position`` looking at ``look_at``.

    Returns
    -------
    (3, 3) float64
        Columns: device x (image right), device y (image down), device z
        (boresight), written in the modeling frame.

    Notes
    -----
    The device frame is right-handed with z along the boresight, x to the right
    of the image and y down the image; ``up`` fixes the roll so that device -y
    lies in the plane of ``up`` and the boresight.

    Examples
    --------
    >>> import crossview as cv
    >>> R = cv.look_at_rotation([0, -100, 0], [0, 0, 0], [0, 0, 1])
    >>> (R[:, 2].round(9) + 0.0).tolist()  # the device's boresight (its z axis) points at the target
    [0.0, 1.0, 0.0]
    """
    p = _vector3(position, "position")
    a = _vector3(look_at, "look_at")
    u = _vector3(up, "up")
    z = a - p
    nz = np.linalg.norm(z)
    if nz == 0:
        raise InputError("look_at: equals position, so there is no view direction")
    z /= nz
    if np.linalg.norm(u) == 0:
        raise InputError("up: must not be zero")
    x = np.cross(z, u)
    nx = np.linalg.norm(x)
    if nx < 1e-9 * np.linalg.norm(u):
        raise InputError("up: parallel to the view direction (look_at - position), so the roll is undefined")
    x /= nx
    y = np.cross(z, x)
    return np.column_stack([x, y, z])
