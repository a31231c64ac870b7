"""Scenes: objects (solids) and sensors, from scene files; their simulated range images."""

from .scene import Scene, load_scene, load_views, volume_between
from .schema import parse_sensor

__all__ = ["Scene", "load_scene", "load_views", "parse_sensor", "volume_between"]
