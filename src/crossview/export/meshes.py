"""The model's mesh in the formats mesh tools open (trimesh's writers)."""

from __future__ import annotations

from pathlib import Path

from .._files import atomic_write
from ._kinds import file_type

__all__ = ["MESH_TYPES", "write_mesh"]

#: extension -> what it is
MESH_TYPES = {".stl": "binary STL", ".obj": "Wavefront OBJ", ".ply": "binary PLY", ".glb": "binary glTF",
              ".gltf": "glTF with its buffer embedded", ".off": "OFF"}


def write_mesh(model, path, open: bool = False) -> Path:
    """Write the model's mesh (:meth:`CrossSectionModel.to_mesh`) as the extension says.

    Parameters
    ----------
    model : CrossSectionModel
        Complete, unless ``open``.
    path : str or Path
        ``.stl``, ``.obj``, ``.ply``, ``.glb``, ``.gltf`` or ``.off``; written whole or not at all.
    open : bool, optional
        The seen surface of an incomplete model (not watertight).

    Returns
    -------
    Path

    Notes
    -----
    Coordinates are the modeling frame's, in the model's units (formats carry no unit; glTF
    readers assume metres). Vertices are shared: readers that merge by position find the
    same mesh (watertight when the model is complete).

    Examples
    --------
    >>> import os, tempfile, trimesh, crossview as cv
    >>> scene = cv.load_scene("examples/seed.toml")
    >>> model = cv.CrossSectionModel(cv.parse_planes("z:5:55:10"))
    >>> for view in scene.scan():
    ...     _ = model.update(view)
    >>> path = cv.write_mesh(model, os.path.join(tempfile.mkdtemp(), "seed.glb"))
    >>> trimesh.load(path, force="mesh").is_watertight
    True
    """
    ext = file_type(path, MESH_TYPES, "a mesh")
    mesh = model.to_mesh(open=open)
    if ext == ".gltf":
        data = mesh.export(file_type="gltf", embed_buffers=True)
        data = data["model.gltf"] if isinstance(data, dict) else data
    else:
        data = mesh.export(file_type=ext[1:])
    blob = data if isinstance(data, bytes) else data.encode()
    atomic_write(Path(path), lambda fh: fh.write(blob))
    return Path(path)
