"""A scene: solids ORed together and the sensors that look at them."""

from __future__ import annotations

from functools import cached_property
from pathlib import Path
from typing import Callable

from ..errors import InputError
from ..rangeimage import RangeImage
from ..rbuffer import RBuffer
from ..rbuffer.triangulation import stripe_frames, sweep
from ..sensors import REASONS, Sensor, TriangulationDevice, apply_noise
from .schema import UNITS, parse_scene, read_scene_file
from ..solids import Solid, union

__all__ = ["Scene", "load_scene", "load_views", "volume_between"]


class Scene:
    """Named solids (their union is the scene's object) and sensors.

    Parameters
    ----------
    objects : sequence of (name, Solid)
        Top-level objects; the scene is their union (OR).
    sensors : sequence of Sensor
    units : str
        Length unit of all coordinates (e.g. "mm").

    Examples
    --------
    >>> import crossview as cv
    >>> ball = cv.sphere([0, 0, 0], 20)
    >>> eye = cv.Sensor("eye", cv.SphericalDevice(32, 32, (-8, 8), (-8, 8)),
    ...                 cv.Pose(cv.look_at_rotation([0, -200, 0], [0, 0, 0], [0, 0, 1]), [0, -200, 0]))
    >>> (view,) = cv.Scene([("ball", ball)], [eye]).scan()
    >>> import numpy as np
    >>> bool(abs(float(np.nanmin(view.ranges)) - 180.0) < 0.1)  # the ball's near side
    True
    """

    def __init__(self, objects, sensors=(), units: str = "mm", source: Path | None = None):
        self.objects = tuple((str(n), s) for n, s in objects)
        if not self.objects:
            raise InputError("scene: needs at least one object")
        for n, s in self.objects:
            if not isinstance(s, Solid):
                raise InputError(f"scene object {n!r}: expected a Solid, got {type(s).__name__}")
        self.sensors = tuple(sensors)
        for s in self.sensors:
            if not isinstance(s, Sensor):
                raise InputError(f"scene sensors: expected Sensor values, got {type(s).__name__}")
        if units not in UNITS:
            raise InputError(f"units: {units!r} is not one of {', '.join(UNITS)}")
        self.units = units
        self.source = source

    @cached_property
    def solid(self) -> Solid:
        """The union of the top-level objects: the ground truth of every view."""
        solids = [s for _, s in self.objects]
        return solids[0] if len(solids) == 1 else union(solids)

    @cached_property
    def rbuffer(self) -> RBuffer:
        return RBuffer(self.objects)

    def sensor(self, name: str) -> Sensor:
        for s in self.sensors:
            if s.name == name:
                return s
        raise InputError(f"sensor: no sensor named {name!r} (have: {', '.join(s.name for s in self.sensors)})")

    def scan_sensor(self, sensor: Sensor) -> RangeImage:
        """Simulate one range image of this scene from ``sensor``."""
        if isinstance(sensor.device, TriangulationDevice):
            return self._sweep(sensor)
        hit = self.rbuffer.cast(sensor.device, sensor.pose, sensor.max_range)
        ranges = hit.ranges
        if sensor.noise is not None and not sensor.noise.is_zero:
            ranges = apply_noise(ranges, hit.incidence, sensor.noise, sensor.max_range)
        return RangeImage(ranges, sensor.device, sensor.pose, units=self.units, name=sensor.name,
                          noise=sensor.noise, max_range=sensor.max_range, object_ids=hit.object_ids,
                          incidence=hit.incidence, object_names=[n for n, _ in self.objects])

    def _sweep(self, sensor: Sensor) -> RangeImage:
        """A triangulation sensor's range image: grid (mirror step, camera row), the camera rays
        through the stripe as a GridDevice, the reason of every missing element kept."""
        res = sweep(self.rbuffer, sensor.device, sensor.pose, sensor.max_range)
        return RangeImage.from_points(res.points, sensor.pose, units=self.units, name=sensor.name,
                                      max_range=sensor.max_range, object_ids=res.object_ids,
                                      object_names=[n for n, _ in self.objects], reasons=res.reasons,
                                      reason_names=REASONS)

    def stripe_frames(self, sensor: Sensor | str, step: int):
        """A triangulation sensor's two camera frames at mirror ``step``, without and with the
        laser: (image_rows, image_cols) uint8 each (see :func:`crossview.rbuffer.stripe_frames`)."""
        s = self.sensor(sensor) if isinstance(sensor, str) else sensor
        if not isinstance(s.device, TriangulationDevice):
            raise InputError(f"sensor {s.name}: stripe frames need a triangulation sensor, not {s.device.type}")
        return stripe_frames(self.rbuffer, s.device, s.pose, step)

    def scan(self, progress: Callable[[int, int], None] | None = None) -> list[RangeImage]:
        """One RangeImage per sensor, in file order."""
        if not self.sensors:
            raise InputError("scene: has no [[sensor]] to scan with")
        views = []
        for k, s in enumerate(self.sensors):
            views.append(self.scan_sensor(s))
            if progress is not None:
                progress(k + 1, len(self.sensors))
        return views

    def __repr__(self):
        return f"<Scene {len(self.objects)} objects, {len(self.sensors)} sensors, {self.units}>"


def volume_between(scene: Scene, planes) -> float | None:
    """The exact volume of the scene's object between a parallel family's first and last
    planes (what a model on those planes can know), or None for other families."""
    if not hasattr(planes, "heights"):
        return None
    offset = float(planes.normal @ planes.origin)
    lo, hi = offset + float(min(planes.heights)), offset + float(max(planes.heights))
    return scene.solid.slab(planes.normal, lo, hi).volume


def load_scene(path) -> Scene:
    """Read a scene TOML file (see docs/scene-files.md).

    Examples
    --------
    >>> import os, tempfile, crossview as cv
    >>> path = os.path.join(tempfile.mkdtemp(), "ball.toml")
    >>> _ = open(path, "w").write('''
    ... [[object]]
    ... name = "ball"
    ... shape = "sphere"
    ... center = [0, 0, 0]
    ... radius = 10
    ... ''')
    >>> scene = cv.load_scene(path)
    >>> scene.units, len(scene.sensors), round(scene.solid.volume / 4188.79, 2)
    ('mm', 0, 1.0)
    """
    data, base = read_scene_file(path)
    units, objects, sensors = parse_scene(data, base)
    return Scene(objects, sensors, units, source=Path(path))


def load_views(paths) -> tuple[list, "Scene | None"]:
    """(views, the last scene or None) from scene files (simulated: every sensor's view) and
    range-image or scanner files (read: :func:`crossview.rangeimage.readers.read_views`), in order."""
    from ..rangeimage.readers import read_views

    views, scene = [], None
    for path in paths:
        if str(path).endswith(".toml"):
            scene = load_scene(path)
            views.extend(scene.scan())
        else:
            views.extend(read_views(path))
    return views, scene
