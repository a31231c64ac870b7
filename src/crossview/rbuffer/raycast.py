"""The r-buffer: the nearest range along every beam, cast by Embree.

The seed's modified z-buffer keeps, per beam, the minimum range over all the
solids of the scene; that minimum is the range to the surface of their union
(the OR) for a sensor outside every solid. Embree (through embreex) finds the
nearest hit among all objects at once; the object hit and the incidence angle
come with it.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from ..errors import InputError
from ..geometry import Pose
from ..scene.solids import Solid
from ..sensors.devices import DeviceModel

__all__ = ["RBuffer", "RBufferResult"]

#: Rays per task handed to a worker thread: large enough that Python overhead
#: is small, small enough that both cores stay busy to the end.
_CHUNK = 1 << 16


class RBufferResult:
    """What one cast gives, per pixel.

    Attributes
    ----------
    ranges : (H, W) float32, scene units; NaN = no return
    object_ids : (H, W) int16; index of the object hit, -1 = none
    incidence : (H, W) float32, radians; angle between beam and surface normal, NaN = no return
    """

    __slots__ = ("ranges", "object_ids", "incidence")

    def __init__(self, ranges, object_ids, incidence):
        self.ranges = ranges
        self.object_ids = object_ids
        self.incidence = incidence


class RBuffer:
    """An Embree scene of named solids, ready to cast device grids against.

    Parameters
    ----------
    objects : sequence of (name, Solid)
        The scene's top-level objects; object index k is the k-th pair.
    threads : int, optional
        Worker threads for casting (default: all cores).
    """

    def __init__(self, objects, threads: int | None = None):
        self.names = tuple(name for name, _ in objects)
        if not self.names:
            raise InputError("r-buffer: the scene has no objects")
        if len(self.names) > np.iinfo(np.int16).max:
            raise InputError(f"r-buffer: too many objects ({len(self.names)})")
        self._scene = rtcore_scene.EmbreeScene()
        self._meshes = []  # keep the embreex geometries alive with the scene
        for name, solid in objects:
            if not isinstance(solid, Solid):
                raise InputError(f"r-buffer: object {name!r} is not a Solid")
            v, f = solid.triangles()
            if len(f) == 0:
                continue
            self._meshes.append(TriangleMesh(self._scene, v.astype(np.float32), f.astype(np.int32)))
        # embreex numbers geometries in insertion order; empty solids were skipped.
        self._geom_to_object = np.array(
            [k for k, (_, s) in enumerate(objects) if s.num_triangles > 0] + [-1], np.int16)
        self.threads = threads or os.cpu_count() or 1

    def cast(self, device: DeviceModel, pose: Pose, max_range: float = np.inf) -> RBufferResult:
        """Cast every beam of ``device`` placed at ``pose``; keep the nearest hit."""
        dirs = device.directions().reshape(-1, 3)
        n = dirs.shape[0]
        R = pose.rotation.astype(np.float64)
        t = pose.translation.astype(np.float32)
        ranges = np.empty(n, np.float32)
        ids = np.empty(n, np.int16)
        inc = np.empty(n, np.float32)
        origins = np.broadcast_to(t, (min(n, _CHUNK), 3)).copy()

        def work(start):
            stop = min(start + _CHUNK, n)
            d = (dirs[start:stop] @ R.T).astype(np.float32)
            o = origins[: stop - start]
            hit = self._scene.run(o, d, output=1)
            tfar = hit["tfar"]
            geom = hit["geomID"]
            miss = (geom < 0) | ~(tfar < max_range)
            ranges[start:stop] = np.where(miss, np.nan, tfar)
            ids[start:stop] = np.where(miss, -1, self._geom_to_object[geom])
            ng = hit["Ng"]
            with np.errstate(invalid="ignore", divide="ignore"):  # misses have Ng = 0
                cos = np.abs(np.einsum("ij,ij->i", ng, d)) / np.linalg.norm(ng, axis=1)
                inc[start:stop] = np.where(miss, np.nan, np.arccos(np.minimum(cos, 1.0)))

        starts = range(0, n, _CHUNK)
        if self.threads > 1 and n > _CHUNK:
            with ThreadPoolExecutor(self.threads) as pool:
                list(pool.map(work, starts))
        else:
            for s in starts:
                work(s)
        shape = device.shape
        return RBufferResult(ranges.reshape(shape), ids.reshape(shape), inc.reshape(shape))
