"""Frames, poses and planes shared by every stage."""

from .plane import Plane
from .pose import Pose, look_at_rotation, rotation_matrix

__all__ = ["Plane", "Pose", "look_at_rotation", "rotation_matrix"]
