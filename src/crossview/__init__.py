"""crossview: cross-section models from range images, computed in the device frame.

Public API (see docs/):

- scenes and solids: :func:`load_scene`, :class:`Scene`, :class:`Solid` and the
  primitives :func:`box`, :func:`sphere`, :func:`ellipsoid`, :func:`cylinder`,
  :func:`cone`, :func:`torus`, :func:`mesh`, and :func:`union`,
  :func:`difference`, :func:`intersection`;
- sensors: :class:`Sensor`, :class:`SphericalDevice`, :class:`PinholeDevice`,
  :class:`NoiseModel`, :class:`Pose`;
- range images: :class:`RangeImage`, :func:`load_view`;
- displays: :func:`intensity_image`, :func:`floating_horizon`;
- cross-sections: :class:`ParallelPlanes`, :class:`GuidePlanes`,
  :class:`RadialPlanes`, :func:`extract_sections` (curves as :class:`Curve`
  in :class:`Sections`), :func:`parse_planes`, :func:`median_ranges`,
  :func:`jump_edge_map`;
- the model: :class:`CrossSectionModel` (``to_mesh``), :class:`Gap`;
- files for other tools: :func:`write_contours` (JSON, DXF, SVG, CSV), :func:`write_points`
  (PLY, XYZ, CSV, LAS, LAZ), :func:`write_mesh` (STL, OBJ, PLY, glTF, GLB, OFF),
  :func:`contours_document`, :func:`read_contours`, :func:`model_points`.
"""

from .errors import CrossviewError, FileFormatError, GeometryError, InputError, ModelIncompleteError, SceneError
from .geometry import Plane, Pose, look_at_rotation, rotation_matrix
from .solids import Solid, box, cone, cylinder, difference, ellipsoid, intersection, mesh, sphere, torus, union
from .scene import Scene, load_scene
from .sensors import GridDevice, NoiseModel, PinholeDevice, Sensor, SphericalDevice
from .rbuffer import RBuffer
from .rangeimage import RangeImage, load_view
from .display import floating_horizon, intensity_image
from .model import CrossSectionModel, Gap
from .sections import (Curve, GuidePlanes, ParallelPlanes, RadialPlanes, Sections, extract_sections,
                       jump_edge_map, median_ranges, parse_planes)

from .export import contours_document, model_points, read_contours, write_contours, write_mesh, write_points
from ._version import __version__

__all__ = [
    "CrossviewError", "FileFormatError", "GeometryError", "InputError", "ModelIncompleteError", "SceneError",
    "Plane", "Pose", "look_at_rotation", "rotation_matrix",
    "Scene", "Solid", "box", "cone", "cylinder", "difference", "ellipsoid", "intersection", "load_scene", "mesh",
    "sphere", "torus", "union",
    "GridDevice", "NoiseModel", "PinholeDevice", "Sensor", "SphericalDevice",
    "RBuffer", "RangeImage", "load_view",
    "floating_horizon", "intensity_image",
    "Curve", "GuidePlanes", "ParallelPlanes", "RadialPlanes", "Sections", "extract_sections",
    "jump_edge_map", "median_ranges", "parse_planes",
    "CrossSectionModel", "Gap",
    "contours_document", "model_points", "read_contours", "write_contours", "write_mesh", "write_points",
    "__version__",
]
