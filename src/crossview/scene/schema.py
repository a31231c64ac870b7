"""Scene files (TOML): parse and check every key, build solids and sensors.

Every mistake is reported as a :class:`SceneError` naming the key, in the form
``object[2] 'cone'.radius_top: must be non-negative, got -1``.
See docs/scene-files.md for the schema.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .._files import read_toml
from ..errors import InputError, SceneError
from ..limits import MAX_NESTING
from ..geometry import Pose, look_at_rotation, rotation_matrix
from ..sensors import NoiseModel, PinholeDevice, Sensor, SphericalDevice, TriangulationDevice
from .. import solids as S

__all__ = ["SceneParts", "parse_scene", "read_scene_file", "UNITS", "SHAPES", "SENSOR_TYPES"]

UNITS = ("um", "mm", "cm", "m", "in", "ft")
BOOLEANS = ("union", "difference", "intersection")
SENSOR_TYPES = ("spherical", "pinhole", "triangulation")

_TRANSFORM_KEYS = ("rotation", "translation", "scale")
# Per shape: required keys, optional keys (besides name, shape, transforms, tessellation).
SHAPES = {
    "box": (("center", "size"), ()),
    "sphere": (("center", "radius"), ()),
    "ellipsoid": (("center", "radii"), ()),
    "cylinder": (("base", "axis", "height", "radius"), ()),
    "cone": (("base", "axis", "height", "radius_bottom", "radius_top"), ()),
    "torus": (("center", "axis", "major_radius", "minor_radius"), ()),
    "mesh": (("file",), ()),
    "union": (("operands",), ()),
    "difference": (("operands",), ()),
    "intersection": (("operands",), ()),
}


class _Table:
    """A TOML table being read: every key must be used exactly once or it is unknown."""

    def __init__(self, data, where: str):
        if not isinstance(data, dict):
            raise SceneError(f"{where}: expected a table, got {type(data).__name__}")
        self.data = data
        self.where = where
        self.used: set[str] = set()

    def key(self, k: str) -> str:
        return f"{self.where}.{k}" if self.where else k

    def has(self, k: str) -> bool:
        return k in self.data

    def get(self, k: str, default=None, required: bool = False):
        self.used.add(k)
        if k not in self.data:
            if required:
                raise SceneError(f"{self.key(k)}: missing")
            return default
        return self.data[k]

    def number(self, k, default=None, required=False, positive=False, nonneg=False):
        v = self.get(k, default, required)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SceneError(f"{self.key(k)}: expected a finite number, got {v!r}")
        if positive and v <= 0:
            raise SceneError(f"{self.key(k)}: must be positive, got {v!r}")
        if nonneg and v < 0:
            raise SceneError(f"{self.key(k)}: must not be negative, got {v!r}")
        return float(v)

    def integer(self, k, default=None, required=False, positive=False):
        v = self.get(k, default, required)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int):
            raise SceneError(f"{self.key(k)}: expected an integer, got {v!r}")
        if positive and v <= 0:
            raise SceneError(f"{self.key(k)}: must be a positive integer, got {v!r}")
        return v

    def vector(self, k, n=3, default=None, required=False):
        v = self.get(k, default, required)
        if v is None:
            return None
        if (not isinstance(v, list) or len(v) != n
                or any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in v)):
            raise SceneError(f"{self.key(k)}: expected {n} finite numbers, got {v!r}")
        return [float(x) for x in v]

    def string(self, k, default=None, required=False, choices=None):
        v = self.get(k, default, required)
        if v is None:
            return None
        if not isinstance(v, str):
            raise SceneError(f"{self.key(k)}: expected a string, got {v!r}")
        if choices is not None and v not in choices:
            raise SceneError(f"{self.key(k)}: {v!r} is not one of {', '.join(choices)}")
        return v

    def finish(self, allowed=None):
        """Refuse keys nobody read; ``allowed`` lists the table's keys when not all were read."""
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            names = sorted(set(self.used) | set(allowed or ()))
            raise SceneError(f"{self.key(unknown[0])}: unknown key (allowed here: {', '.join(names)})")


def read_scene_file(path) -> tuple[dict, Path]:
    """(the file's table, its folder): relative paths in a scene are the file's."""
    return read_toml(path, "scene file", SceneError), Path(path).parent


class SceneParts(NamedTuple):
    """A checked scene table's parts (see :func:`parse_scene`)."""

    units: str
    objects: list  # (name, Solid) of the top-level objects, in file order
    sensors: list  # Sensor, in file order


def parse_scene(data: dict, base_dir: Path = Path(".")) -> SceneParts:
    """Check a scene table and build its parts.

    Returns
    -------
    SceneParts
        units : str
        objects : list of (name, Solid)
            The top-level objects, in file order (operands of Booleans excluded).
        sensors : list of Sensor
            In file order.
    """
    top = _Table(data, "")
    units = top.string("units", default="mm", choices=UNITS)
    rel_tol = top.number("tessellation", default=S.DEFAULT_TOLERANCE, positive=True)
    raw_objects = top.get("object", default=[])
    raw_sensors = top.get("sensor", default=[])
    top.finish()
    if not isinstance(raw_objects, list) or not raw_objects:
        raise SceneError("object: the scene needs at least one [[object]]")
    if not isinstance(raw_sensors, list):
        raise SceneError("sensor: expected an array of tables [[sensor]]")
    objects = _build_objects(raw_objects, base_dir, rel_tol)
    sensors = []
    names = set()
    for k, raw in enumerate(raw_sensors):
        s = _build_sensor(raw, f"sensor[{k}]")
        if s.name in names:
            raise SceneError(f"sensor[{k}].name: {s.name!r} is used twice")
        names.add(s.name)
        sensors.append(s)
    return SceneParts(units, objects, sensors)


def _build_objects(raw_objects, base_dir: Path, rel_tol: float):
    tables: dict[str, _Table] = {}
    order = []
    for k, raw in enumerate(raw_objects):
        t = _Table(raw, f"object[{k}]")
        name = t.string("name", required=True)
        if not name:
            raise SceneError(f"object[{k}].name: must not be empty")
        t.where = f"object[{k}] {name!r}"
        if name in tables:
            raise SceneError(f"object[{k}].name: {name!r} is used twice")
        tables[name] = t
        order.append(name)
    used_as_operand: dict[str, str] = {}
    for name in order:
        t = tables[name]
        shape = t.string("shape", required=True, choices=tuple(SHAPES))
        if shape in BOOLEANS:
            ops = t.get("operands", required=True)
            if not isinstance(ops, list) or len(ops) < 2 or not all(isinstance(o, str) for o in ops):
                raise SceneError(f"{t.key('operands')}: expected a list of at least two object names, got {ops!r}")
            for o in ops:
                if o not in tables:
                    raise SceneError(f"{t.key('operands')}: no object named {o!r}")
                if o == name:
                    raise SceneError(f"{t.key('operands')}: {name!r} cannot be its own operand")
                if o in used_as_operand:
                    raise SceneError(f"{t.key('operands')}: {o!r} is already an operand of {used_as_operand[o]!r}")
                used_as_operand[o] = name
    # Built without recursion (a chain of a thousand nested Booleans is a legal file), each
    # object once its operands are: depth-first, iteratively.
    built: dict = {}
    depth: dict[str, int] = {}
    for root in order:
        if root in built:
            continue
        stack, entered = [root], set()
        while stack:
            name = stack[-1]
            if name in built:
                stack.pop()
                continue
            ops = tables[name].get("operands") if tables[name].get("shape") in BOOLEANS else []
            if name not in entered:
                entered.add(name)
                for o in ops:
                    if o in entered and o not in built:
                        raise SceneError(f"{tables[name].where}.operands: Boolean operands form a cycle")
                    if o not in built:
                        stack.append(o)
                continue
            depth[name] = 1 + max((depth[o] for o in ops), default=0)
            if depth[name] > MAX_NESTING:
                raise SceneError(f"{tables[name].where}.operands: Booleans nested {depth[name]} deep, more than "
                                 f"the {MAX_NESTING} a scene may have")
            built[name] = _build_object(tables[name], base_dir, rel_tol, built.__getitem__)
            stack.pop()
    out = []
    for n in order:
        if n in used_as_operand:
            continue
        solid = _evaluate(built[n]) if isinstance(built[n], _Boolean) else built[n]
        if isinstance(built[n], _Boolean) and solid.is_empty:
            raise SceneError(f"{tables[n].where}: the solid is empty")
        out.append((n, solid))
    return out


class _Boolean:
    """A Boolean not computed yet: its kind and operands (Solids or _Boolean).

    Booleans of one kind that nest are one Boolean of all their operands (a union of unions;
    a difference whose first operand is a difference takes all the others from that one's
    first), computed once by manifold3d's batch Boolean: a chain of nested unions costs what
    one union of all its solids costs, and no intermediate solid is kept.
    """

    __slots__ = ("kind", "ops")

    def __init__(self, kind: str, ops: list):
        flat = []
        for i, o in enumerate(ops):
            if isinstance(o, _Boolean) and o.kind == kind and (kind != "difference" or i == 0):
                flat.extend(o.ops)
            else:
                flat.append(o)
        self.kind = kind
        self.ops = flat

    def transformed(self, f) -> "_Boolean":
        """The same Boolean of the operands moved by ``f`` (a rigid or scaling map commutes with
        every Boolean)."""
        return _Boolean(self.kind, [o.transformed(f) if isinstance(o, _Boolean) else f(o) for o in self.ops])


def _evaluate(node: _Boolean) -> S.Solid:
    """The solid of a Boolean tree, operands first, without recursion."""
    functions = {"union": S.union, "difference": S.difference, "intersection": S.intersection}
    done: dict[int, S.Solid] = {}
    stack = [node]
    while stack:
        b = stack[-1]
        pending = [o for o in b.ops if isinstance(o, _Boolean) and id(o) not in done]
        if pending:
            stack.extend(pending)
            continue
        done[id(b)] = functions[b.kind]([done[id(o)] if isinstance(o, _Boolean) else o for o in b.ops])
        stack.pop()
    return done[id(node)]


def _build_object(t: _Table, base_dir: Path, rel_tol: float, build):
    shape = t.get("shape")
    required, _ = SHAPES[shape]
    rel = t.number("tessellation", default=rel_tol, positive=True)
    kw = {"relative_tolerance": rel, "name": t.where}
    try:
        if shape == "box":
            solid = S.box(t.vector("center", required=True), t.vector("size", required=True), name=t.where)
        elif shape == "sphere":
            solid = S.sphere(t.vector("center", required=True), t.number("radius", required=True, positive=True), **kw)
        elif shape == "ellipsoid":
            solid = S.ellipsoid(t.vector("center", required=True), t.vector("radii", required=True), **kw)
        elif shape == "cylinder":
            solid = S.cylinder(t.vector("base", required=True), t.vector("axis", required=True),
                               t.number("height", required=True, positive=True), _radius(t, "radius"), **kw)
        elif shape == "cone":
            solid = S.cone(t.vector("base", required=True), t.vector("axis", required=True),
                           t.number("height", required=True, positive=True),
                           _radius(t, "radius_bottom"), _radius(t, "radius_top"), **kw)
        elif shape == "torus":
            solid = S.torus(t.vector("center", required=True), t.vector("axis", required=True),
                            t.number("major_radius", required=True, positive=True),
                            t.number("minor_radius", required=True, positive=True), **kw)
        elif shape == "mesh":
            f = t.string("file", required=True)
            solid = S.mesh(base_dir / f, name=t.where)
        else:
            solid = _Boolean(shape, [build(o) for o in t.get("operands")])  # computed when the scene is built
        solid = _apply_transforms(t, solid)
    except SceneError:
        raise
    except InputError as exc:
        raise SceneError(str(exc)) from None
    t.finish()
    if not isinstance(solid, _Boolean) and solid.is_empty:
        raise SceneError(f"{t.where}: the solid is empty")
    return solid


def _radius(t: _Table, k: str):
    v = t.get(k, required=True)
    if isinstance(v, list):
        return t.vector(k, n=2)
    return t.number(k, required=True, nonneg=True)


def _apply_transforms(t: _Table, solid):
    """Scale, then rotate, then translate, all about the modeling origin (a Boolean not yet
    computed moves its operands)."""
    steps = []
    if t.has("scale"):
        s = t.get("scale")
        if isinstance(s, list):
            s = t.vector("scale")
        else:
            s = t.number("scale", positive=True)
        steps.append(lambda x, s=s: x.scaled(s))
    if t.has("rotation"):
        R = rotation_matrix(t.get("rotation"), t.key("rotation"))
        steps.append(lambda x, R=R: x.rotated(R))
    if t.has("translation"):
        v = t.vector("translation")
        steps.append(lambda x, v=v: x.translated(v))
    for f in steps:
        solid = solid.transformed(f) if isinstance(solid, _Boolean) else f(solid)
    return solid


def parse_sensor(raw, where: str = "sensor") -> Sensor:
    """A sensor from a table as scene files write one (``[[sensor]]``, docs/scene-files.md);
    errors name ``where`` and the key."""
    return _build_sensor(raw, where)


def _build_sensor(raw, where: str) -> Sensor:
    t = _Table(raw, where)
    name = t.string("name", required=True)
    t.where = f"{where} {name!r}"
    kind = t.string("type", required=True, choices=SENSOR_TYPES)
    if kind != "triangulation":
        rows = t.integer("rows", required=True, positive=True)
        cols = t.integer("cols", required=True, positive=True)
    position = t.vector("position", required=True)
    try:
        if t.has("rotation"):
            if t.has("look_at") or t.has("up"):
                raise SceneError(f"{t.key('rotation')}: give either rotation or look_at/up, not both")
            R = rotation_matrix(t.get("rotation"), t.key("rotation"))
        else:
            look = t.vector("look_at", required=True)
            up = t.vector("up", default=[0.0, 0.0, 1.0])
            R = look_at_rotation(position, look, up)
        if kind == "spherical":
            device = SphericalDevice(rows, cols, _pair(t, "alpha"), _pair(t, "beta"))
        elif kind == "pinhole":
            device = _pinhole(t, rows, cols)
        else:
            device = _triangulation(t)
        max_range = t.number("max_range", positive=True)
        max_range = math.inf if max_range is None else max_range
        noise = None
        if t.has("noise") and kind == "triangulation":
            raise SceneError(f"{t.key('noise')}: a triangulation sensor's noise is its camera's "
                             f"(camera_noise, in grey levels), not a range noise table")
        if t.has("noise"):
            nt = _Table(t.get("noise"), t.key("noise"))
            names = NoiseModel.__dataclass_fields__
            args = {k: nt.get(k) for k in list(nt.data) if k in names}
            nt.finish(allowed=names)
            noise = NoiseModel(**args)
        t.finish()
        return Sensor(name, device, Pose(R, np.asarray(position)), max_range, noise)
    except SceneError:
        raise
    except InputError as exc:
        # Device, pose and noise messages start with their key: prefix the sensor.
        raise SceneError(f"{t.where}.{exc}") from None


def _pair(t: _Table, k: str):
    return t.vector(k, n=2, required=True)


def _triangulation(t: _Table) -> TriangulationDevice:
    """The laser-stripe sensor's keys (docs/scene-files.md, docs/triangulation.md)."""
    args = {"steps": t.integer("steps", required=True, positive=True), "theta": _pair(t, "theta"),
            "baseline": t.number("baseline", required=True),
            "focal_length": t.number("focal_length", required=True, positive=True),
            "image_rows": t.integer("image_rows", required=True, positive=True),
            "image_cols": t.integer("image_cols", required=True, positive=True),
            "aspect_ratio_x": t.number("aspect_ratio_x", required=True, positive=True),
            "aspect_ratio_y": t.number("aspect_ratio_y", required=True, positive=True)}
    for k in ("offset", "cx", "cy"):
        if t.has(k):
            args[k] = t.number(k)
    if t.has("mode"):
        args["mode"] = t.string("mode", choices=("image", "geometric"))
    for k in ("stripe_width",):
        if t.has(k):
            args[k] = t.number(k, positive=True)
    for k in ("laser_power", "ambient", "camera_noise", "threshold"):
        if t.has(k):
            args[k] = t.number(k, nonneg=True)
    if t.has("seed"):
        args["seed"] = t.integer("seed")
    return TriangulationDevice(**args)


def _pinhole(t: _Table, rows: int, cols: int) -> PinholeDevice:
    if t.has("fov_x"):
        for k in ("fx", "fy"):
            if t.has(k):
                raise SceneError(f"{t.key(k)}: give either fov_x (and fov_y) or fx/fy, not both")
        fov_x = t.number("fov_x", positive=True)
        fov_y = t.number("fov_y", positive=True)
        for k, v in (("fov_x", fov_x), ("fov_y", fov_y)):
            if v is not None and v >= 180:
                raise SceneError(f"{t.key(k)}: must be below 180 degrees, got {v}")
        d = PinholeDevice.from_fov(rows, cols, fov_x, fov_y)
        cx = t.number("cx", default=d.cx)
        cy = t.number("cy", default=d.cy)
        return PinholeDevice(rows, cols, d.fx, d.fy, cx, cy)
    fx = t.number("fx", required=True, positive=True)
    fy = t.number("fy", default=fx, positive=True)
    cx = t.number("cx", default=(cols - 1) / 2.0)
    cy = t.number("cy", default=(rows - 1) / 2.0)
    return PinholeDevice(rows, cols, fx, fy, cx, cy)
