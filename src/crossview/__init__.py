"""crossview: cross-section models from range images, computed in the device frame.

Public API (see docs/):

- scenes and solids: :func:`load_scene`, :class:`Scene`, :class:`Solid` and the
  primitives :func:`box`, :func:`sphere`, :func:`ellipsoid`, :func:`cylinder`,
  :func:`cone`, :func:`torus`, :func:`mesh`, and :func:`union`,
  :func:`difference`, :func:`intersection`;
- sensors: :class:`Sensor`, :class:`SphericalDevice`, :class:`PinholeDevice`,
  :class:`TriangulationDevice` (:func:`triangulate`), :class:`NoiseModel`, :class:`Pose`;
- range images: :class:`RangeImage`, :func:`load_view`;
- displays: :func:`intensity_image`, :func:`floating_horizon`;
- cross-sections: :class:`ParallelPlanes`, :class:`GuidePlanes`,
  :class:`RadialPlanes`, :func:`extract_sections` (curves as :class:`Curve`
  in :class:`Sections`), :func:`parse_planes`, :func:`median_ranges`,
  :func:`jump_edge_map`;
- the model: :class:`CrossSectionModel` (``to_mesh``), :class:`Gap`;
- files for other tools: :func:`write_contours` (JSON, DXF, SVG, CSV), :func:`write_points`
  (PLY, XYZ, CSV, LAS, LAZ), :func:`write_mesh` (STL, OBJ, PLY, glTF, GLB, OFF),
  :func:`contours_document`, :func:`read_contours`, :func:`model_points`;
- inspection against a design: :func:`inspect`;
- machining: :func:`toolpaths`.
"""

from pathlib import Path as _Path

from ._version import __version__
from . import _kernel_cache

_kernel_cache.guard(_Path(__file__).parent)  # (before any cached kernel loads)

from .errors import CrossviewError, FileFormatError, GeometryError, InputError, ModelIncompleteError, SceneError

# The rest is imported when first used (PEP 562), as scikit-image does: ``import crossview``
# stays light, and ``crossview COMMAND`` starts without loading every dependency.
_LAZY = {
    ".geometry": ["Plane", "Pose", "look_at_rotation", "rotation_matrix"],
    ".solids": ["Solid", "box", "cone", "cylinder", "difference", "ellipsoid", "intersection", "mesh", "sphere",
                "torus", "union"],
    ".scene": ["Scene", "load_scene"],
    ".sensors": ["GridDevice", "NoiseModel", "PinholeDevice", "Sensor", "SphericalDevice", "TriangulationDevice",
                 "triangulate"],
    ".rbuffer": ["RBuffer"],
    ".rangeimage": ["RangeImage", "load_view"],
    ".display": ["floating_horizon", "intensity_image"],
    ".model": ["CrossSectionModel", "Gap"],
    ".sections": ["Curve", "GuidePlanes", "ParallelPlanes", "RadialPlanes", "Sections", "extract_sections",
                  "jump_edge_map", "median_ranges", "parse_planes"],
    ".planning": ["PlannedView", "plan_views", "ring_candidates", "sphere_candidates"],
    ".inspection": ["inspect"],
    ".machining": ["toolpaths"],
    ".export": ["contours_document", "model_points", "read_contours", "write_contours", "write_mesh", "write_points"],
}
_HOME = {name: module for module, names in _LAZY.items() for name in names}

__all__ = [
    "CrossviewError", "FileFormatError", "GeometryError", "InputError", "ModelIncompleteError", "SceneError",
    "Plane", "Pose", "look_at_rotation", "rotation_matrix",
    "Scene", "Solid", "box", "cone", "cylinder", "difference", "ellipsoid", "intersection", "load_scene", "mesh",
    "sphere", "torus", "union",
    "GridDevice", "NoiseModel", "PinholeDevice", "Sensor", "SphericalDevice", "TriangulationDevice", "triangulate",
    "RBuffer", "RangeImage", "load_view",
    "floating_horizon", "intensity_image",
    "Curve", "GuidePlanes", "ParallelPlanes", "RadialPlanes", "Sections", "extract_sections",
    "jump_edge_map", "median_ranges", "parse_planes",
    "CrossSectionModel", "Gap",
    "contours_document", "model_points", "read_contours", "write_contours", "write_mesh", "write_points",
    "PlannedView", "plan_views", "ring_candidates", "sphere_candidates",
    "inspect",
    "toolpaths",
    "__version__",
]


_SUBPACKAGES = {"cli", "database", "display", "export", "geometry", "inspection", "limits", "machining", "model",
                "rangeimage",
                "rbuffer", "scene", "viewer", "planning",
                "sections", "sensors", "solids"}


def __getattr__(name):
    import importlib

    if name in _SUBPACKAGES:
        return importlib.import_module(f".{name}", __name__)
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module 'crossview' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # (once: the next lookup is an ordinary attribute)
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
