"""Sensor models: device beams, poses, noise."""

from .devices import DEVICE_TYPES, DeviceModel, GridDevice, PinholeDevice, SphericalDevice, device_from_dict
from .noise import NoiseModel, apply_noise
from .sensor import Sensor
from .triangulation import REASONS, TriangulationDevice, triangulate

__all__ = ["DEVICE_TYPES", "DeviceModel", "GridDevice", "PinholeDevice", "SphericalDevice", "device_from_dict",
           "NoiseModel", "apply_noise", "Sensor", "TriangulationDevice", "REASONS", "triangulate"]
