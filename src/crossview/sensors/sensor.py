"""A sensor: a device model placed in the modeling frame, with its noise and reach."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError
from ..geometry import Pose
from .devices import DeviceModel
from .noise import NoiseModel

__all__ = ["Sensor"]


@dataclass(frozen=True)
class Sensor:
    """One sensor location of a scene.

    Parameters
    ----------
    name : str
    device : DeviceModel
        The beam model (spherical, pinhole, ...).
    pose : Pose
        Device frame to modeling frame, ``X = R x + t``.
    max_range : float, file units
        Returns at or beyond it are no return (NaN). Default: unlimited.
    noise : NoiseModel or None
        None for a noise-free sensor.

    Examples
    --------
    >>> import crossview as cv
    >>> s = cv.Sensor("front", cv.PinholeDevice(48, 64, 60, 60, 31.5, 23.5),
    ...               cv.Pose(cv.look_at_rotation([0, -300, 0], [0, 0, 0], [0, 0, 1]), [0, -300, 0]))
    >>> s.name, s.device.type
    ('front', 'pinhole')
    """

    name: str
    device: DeviceModel
    pose: Pose
    max_range: float = math.inf
    noise: NoiseModel | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"sensor name: expected a non-empty string, got {self.name!r}")
        if not isinstance(self.device, DeviceModel):
            raise InputError(f"sensor {self.name}: device must be a DeviceModel, got {type(self.device).__name__}")
        if not isinstance(self.pose, Pose):
            raise InputError(f"sensor {self.name}: pose must be a Pose, got {type(self.pose).__name__}")
        mr = self.max_range
        if isinstance(mr, bool) or not isinstance(mr, (int, float)) or not mr > 0:
            raise InputError(f"sensor {self.name}: max_range must be a positive number, got {mr!r}")
        object.__setattr__(self, "max_range", float(mr))
