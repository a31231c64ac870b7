"""Files users open elsewhere: contours (JSON, DXF, SVG, CSV), points (PLY, XYZ, CSV, LAS,
LAZ) and meshes (STL, OBJ, PLY, glTF, GLB), each chosen by the file's extension."""

from .contours import CONTOUR_TYPES, contours_document, read_contours, write_contours
from .meshes import MESH_TYPES, write_mesh
from .points import POINT_TYPES, model_points, write_points

__all__ = ["CONTOUR_TYPES", "MESH_TYPES", "POINT_TYPES", "contours_document", "model_points", "read_contours",
           "write_contours", "write_mesh", "write_points"]
