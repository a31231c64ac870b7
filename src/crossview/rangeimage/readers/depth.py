"""Depth images: a 16-bit PNG or float TIFF of z-depth plus pinhole intrinsics and a pose."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ...errors import FileFormatError, InputError
from ...geometry import Pose
from ..image import RangeImage

__all__ = ["read_depth"]

_KEYS = {"fx", "fy", "cx", "cy", "depth_scale", "units", "pose", "name"}


def read_depth(path, camera=None) -> RangeImage:
    """A range image from a depth image (the common depth-camera layout).

    Parameters
    ----------
    path : str or Path
        16-bit PNG (counts) or float TIFF (depth values); 0 or NaN = no return.
    camera : dict, optional
        ``fx``, ``fy``, ``cx``, ``cy`` (pixels, OpenCV convention: pixel (i, j) at
        (u, v) = (j, i)), ``depth_scale`` (units per count; default 1), ``units``
        (default "mm"), ``pose`` ({"rotation": 3x3, "translation": 3}, camera to
        model; default identity), ``name``. Default: the JSON file next to the image
        with the same stem (``frame.png`` -> ``frame.json``).

    Returns
    -------
    RangeImage
        On a :class:`~crossview.sensors.PinholeDevice`; ranges are along each beam
        (z-depth divided by the beam's z component).
    """
    p = Path(path)
    if not p.is_file():
        raise FileFormatError(f"{p}: depth image not found")
    if camera is None:
        side = p.with_suffix(".json")
        if not side.is_file():
            raise FileFormatError(f"{p}: no camera given and no {side.name} beside it (fx, fy, cx, cy, pose)")
        try:
            camera = json.loads(side.read_text())
        except UnicodeDecodeError:
            raise FileFormatError(f"{side}: not a camera file (not UTF-8 text)") from None
        except (ValueError, RecursionError) as exc:
            raise FileFormatError(f"{side}: not valid JSON ({exc})") from None
        except OSError as exc:
            raise FileFormatError(f"{side}: cannot read ({exc.strerror or exc})") from None
    if not isinstance(camera, dict):
        raise InputError(f"camera: expected a table of fx, fy, cx, cy (and pose), got {type(camera).__name__}")
    unknown = set(camera) - _KEYS
    if unknown:
        raise InputError(f"camera.{sorted(unknown)[0]}: unknown key (allowed: {', '.join(sorted(_KEYS))})")
    for k in ("fx", "fy", "cx", "cy"):
        if k not in camera:
            raise InputError(f"camera.{k}: missing")
    depth = _read_image(p)
    if depth.ndim != 2:
        raise FileFormatError(f"{p}: expected a single-channel depth image, got shape {depth.shape}")
    scale = camera.get("depth_scale", 1.0)
    if not isinstance(scale, (int, float)) or not scale > 0:
        raise InputError(f"camera.depth_scale: must be positive, got {scale!r}")
    pose = Pose.from_dict(camera["pose"]) if "pose" in camera else Pose.identity()
    return RangeImage.from_depth(depth, camera["fx"], camera["fy"], camera["cx"], camera["cy"], pose,
                                 depth_scale=float(scale), units=camera.get("units", "mm"),
                                 name=camera.get("name", p.stem))


def _read_image(p: Path) -> np.ndarray:
    ext = p.suffix.lower()
    try:
        if ext in (".tif", ".tiff"):
            import tifffile

            return np.asarray(tifffile.imread(p))
        from PIL import Image

        with Image.open(p) as img:
            if img.mode not in ("I;16", "I;16B", "I", "F"):
                raise FileFormatError(f"{p}: expected a 16-bit or float depth image, got mode {img.mode!r}")
            return np.asarray(img)
    except FileFormatError:
        raise
    except Exception as exc:  # the image libraries raise many types for damaged files
        raise FileFormatError(f"{p}: cannot read the depth image ({exc})") from None
