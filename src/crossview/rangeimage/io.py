"""Range-image files: the crossview .npz format, PLY range grids, 16-bit PNG.

The crossview range-image file is a ``numpy.savez_compressed`` archive, readable
with numpy alone::

    f = numpy.load("view1.npz")
    ranges = f["ranges"]                  # (H, W) float32, NaN = no return
    meta = json.loads(str(f["meta"]))     # device, pose, units, ...

See docs/file-formats.md for every key.
"""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._files import atomic_write as _atomic_write
from ..errors import FileFormatError, InputError
from ..geometry import Pose
from ..limits import MAX_PIXELS
from ..sensors.devices import device_from_dict
from ..sensors.noise import NoiseModel

if TYPE_CHECKING:  # (annotations only: image.py imports this module)
    from .image import RangeImage

__all__ = ["view_arrays", "write_npz", "read_npz", "write_ply_grid", "write_png16", "FORMAT", "VERSION"]

FORMAT = "crossview-range-image"
VERSION = 1


def _meta(view: "RangeImage") -> dict:
    return {
        "format": FORMAT,
        "version": VERSION,
        "name": view.name,
        "units": view.units,
        "device": view.device.to_dict(),
        "pose": view.pose.to_dict(),
        "max_range": None if math.isinf(view.max_range) else view.max_range,
        "noise": None if view.noise is None else view.noise.to_dict(),
        "object_names": list(view.object_names),
        **({"reason_names": list(view.reason_names)} if view.reasons is not None else {}),
    }


def view_arrays(view: "RangeImage") -> dict:
    """The arrays of a range-image file (see the module docstring)."""
    arrays = {"ranges": view.ranges, "meta": np.array(json.dumps(_meta(view)))}
    if view.object_ids is not None:
        arrays["object_ids"] = view.object_ids
    if view.incidence is not None:
        arrays["incidence"] = view.incidence
    if view.reasons is not None:
        arrays["reasons"] = view.reasons
    if view.device.type == "grid":  # (float32: the device keeps its directions to float32 precision)
        arrays["directions"] = view.device.directions().astype(np.float32)
    return arrays


def write_npz(view: "RangeImage", path) -> None:
    """Save ``view`` losslessly to ``path`` (a crossview .npz range-image file), whole or not at all."""
    arrays = view_arrays(view)
    _atomic_write(Path(path), lambda fh: np.savez_compressed(fh, **arrays))


def _head(source, n: int) -> bytes:
    if hasattr(source, "read"):
        at = source.tell()
        head = source.read(n)
        source.seek(at)
        return head
    with open(source, "rb") as fh:
        return fh.read(n)


def _check_member(f, name: str, p) -> None:
    """Refuse an array whose header claims more pixels than a range image may have, or more
    bytes than its archive member holds (a damaged or forged header), before reading it."""
    info = f.zip.getinfo(f"{name}.npy")
    with f.zip.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
        shape, _, dtype = read(fh, max_header_size=100000)
    if len(shape) < 2:
        return
    rows, cols = int(shape[0]), int(shape[1])
    if rows * cols > MAX_PIXELS:
        raise FileFormatError(f"{p}: {name} claims {rows} x {cols} = {rows * cols:,} pixels, more than the "
                              f"{MAX_PIXELS:,} a range image may have")
    need = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if need > info.file_size:
        raise FileFormatError(f"{p}: {name} claims {need:,} bytes, its archive member holds {info.file_size:,} "
                              f"(damaged)")


def read_npz(source, p) -> dict:
    """The keyword arguments of :class:`RangeImage` read from a range-image file (a path or a
    file object; ``p`` names it in errors), checked as far as the file's structure goes."""
    try:
        if _head(source, 6) == b"\x93NUMPY":  # told apart before numpy reads a whole array
            raise FileFormatError(f"{p}: not a crossview range image (a single numpy array, not an .npz archive)")
        with np.load(source, allow_pickle=False) as f:
            names = set(f.files)
            if "meta" not in names or "ranges" not in names:
                raise FileFormatError(f"{p}: not a crossview range image (no 'meta' or 'ranges' array)")
            for name in names & {"ranges", "directions", "object_ids", "incidence", "reasons"}:
                _check_member(f, name, p)  # from the headers, before any array is read
            meta = json.loads(str(f["meta"]))
            ranges = f["ranges"]
            object_ids = f["object_ids"] if "object_ids" in names else None
            incidence = f["incidence"] if "incidence" in names else None
            reasons = f["reasons"] if "reasons" in names else None
            directions = f["directions"] if "directions" in names else None
    except FileFormatError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as exc:
        raise FileFormatError(f"{p}: not a readable crossview range image ({type(exc).__name__}: {exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise FileFormatError(f"{p}: meta.format is not {FORMAT!r}")
    if not isinstance(meta.get("version"), int) or meta["version"] > VERSION:
        raise FileFormatError(f"{p}: meta.version {meta.get('version')!r} is newer than this crossview reads ({VERSION})")
    if ranges.dtype != np.float32 or ranges.ndim != 2:
        raise FileFormatError(f"{p}: ranges must be a 2-D float32 array, got {ranges.dtype} {ranges.shape}")
    try:
        return {
            "ranges": ranges,
            "device": device_from_dict(meta["device"], directions),
            "pose": Pose.from_dict(meta["pose"]),
            "units": meta["units"],
            "name": meta["name"],
            "noise": None if meta.get("noise") is None else NoiseModel.from_dict(meta["noise"]),
            "max_range": math.inf if meta.get("max_range") is None else meta["max_range"],
            "object_ids": object_ids,
            "incidence": incidence,
            "object_names": meta.get("object_names", ()),
            "reasons": reasons,
            "reason_names": meta.get("reason_names", ()),
        }
    except KeyError as exc:
        raise FileFormatError(f"{p}: meta lacks key {exc.args[0]!r}") from None
    except InputError as exc:
        raise FileFormatError(f"{p}: {exc}") from None


def write_ply_grid(view: "RangeImage", path, frame: str = "device") -> None:
    """Binary PLY point cloud keeping the grid, in the Stanford range-grid layout.

    ``obj_info num_cols`` / ``num_rows`` give the grid; ``element range_grid``
    has one list per pixel (row-major, row 0 first), empty where there is no
    return, else the index of the pixel's vertex. Vertices are in ``frame``
    ("device", as scanners write them, or "model"). The pose and units are
    kept in ``obj_info crossview_*`` lines.
    """
    pts = view.points(frame)
    valid = view.valid.reshape(-1)
    xyz = pts.reshape(-1, 3)[valid].astype("<f4")
    n_cells = valid.size
    index = np.full(n_cells, -1, np.int64)
    index[valid] = np.arange(int(valid.sum()))
    # Each cell: uchar count (0 or 1), then count little-endian int32 indices.
    sizes = 1 + 4 * valid.astype(np.int64)
    offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    grid = np.zeros(int(sizes.sum()), np.uint8)
    grid[offsets] = valid
    idx_bytes = index[valid].astype("<i4").view(np.uint8).reshape(-1, 4)
    pos = offsets[valid][:, None] + 1 + np.arange(4)
    grid[pos] = idx_bytes
    R, t = view.pose.rotation, view.pose.translation
    header = "\n".join([
        "ply",
        "format binary_little_endian 1.0",
        "comment written by crossview",
        f"obj_info num_cols {view.shape[1]}",
        f"obj_info num_rows {view.shape[0]}",
        f"obj_info crossview_units {view.units}",
        f"obj_info crossview_frame {frame}",
        "obj_info crossview_pose_rotation " + " ".join(repr(float(x)) for x in R.reshape(-1)),
        "obj_info crossview_pose_translation " + " ".join(repr(float(x)) for x in t),
        f"element vertex {len(xyz)}",
        "property float x",
        "property float y",
        "property float z",
        f"element range_grid {n_cells}",
        "property list uchar int vertex_indices",
        "end_header",
    ]) + "\n"

    def write(fh):
        fh.write(header.encode("ascii"))
        fh.write(xyz.tobytes())
        fh.write(grid.tobytes())

    _atomic_write(Path(path), write)


QUANTITIES = ("range", "depth")


def write_png16(view: "RangeImage", path, quantity: str = "range", scale: float | None = None) -> float:
    """16-bit greyscale PNG of range or z-depth; 0 = no return.

    Parameters
    ----------
    quantity : {"range", "depth"}
    scale : float, units per count, optional
        Default: the largest value maps to 65535.

    Returns
    -------
    float
        The scale used, also stored in the PNG's ``crossview`` text chunk.
    """
    from PIL import Image, PngImagePlugin

    if quantity not in QUANTITIES:
        raise InputError(f"quantity: {quantity!r} is not one of {', '.join(QUANTITIES)}")
    values = (view.ranges if quantity == "range" else view.depth()).astype(np.float64)
    finite = np.isfinite(values)
    if scale is None:
        top = float(values[finite].max()) if finite.any() else 1.0
        scale = top / 65535.0
    if not scale > 0:
        raise InputError(f"scale: must be positive, got {scale!r}")
    counts = np.zeros(values.shape, np.uint16)
    q = np.round(values[finite] / scale)
    if q.size and q.max() > 65535:
        raise InputError(f"scale: {scale} {view.units} per count overflows 16 bits (max value {values[finite].max()})")
    counts[finite] = np.maximum(q, 1).astype(np.uint16)
    info = PngImagePlugin.PngInfo()
    info.add_text("crossview", json.dumps({"quantity": quantity, "scale": scale, "units": view.units,
                                            "zero": "no return"}))
    img = Image.fromarray(counts)
    _atomic_write(Path(path), lambda fh: img.save(fh, format="PNG", pnginfo=info))
    return float(scale)
