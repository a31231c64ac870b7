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
from typing import NamedTuple

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from ..errors import InputError
from ..geometry import Pose
from ..solids import Solid
from ..sensors.devices import DeviceModel
from ._kernels import cull_beams, model_beams, record_hits

__all__ = ["RBuffer", "RBufferResult"]

#: Rays per task handed to a worker thread: large enough that Python overhead
#: is small, small enough that both cores stay busy to the end.
_CHUNK = 1 << 13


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
    cull : bool
        Skip the beams that provably miss every object (default). Off, every
        beam is cast; the result is the same, only slower.

    Notes
    -----
    All objects go into one Embree geometry; a face-to-object table tells
    which object a hit triangle belongs to. Beams outside every object's
    convex hull, as seen from the sensor, are never cast. The range of a hit is solved in float64
    against the hit triangle's plane, so it is exact for the tessellation.

    Examples
    --------
    >>> import numpy as np, crossview as cv
    >>> rb = cv.RBuffer([("ball", cv.sphere([0, 0, 0], 10))])
    >>> hit = rb.cast(cv.PinholeDevice(3, 3, 10, 10, 1, 1), cv.Pose(np.eye(3), [0, 0, -50]))
    >>> bool(abs(float(hit.ranges[1, 1]) - 40.0) < 0.01), int(hit.object_ids[1, 1])  # the nearest range per beam
    (True, 0)
    """

    def __init__(self, objects, threads: int | None = None, cull: bool = True):
        objects = list(objects)
        self.names = tuple(name for name, _ in objects)
        if not self.names:
            raise InputError("r-buffer: the scene has no objects")
        if len(self.names) > np.iinfo(np.int16).max:
            raise InputError(f"r-buffer: too many objects ({len(self.names)})")
        verts, faces, owner, hulls = [], [], [], []
        offset = 0
        for k, (name, solid) in enumerate(objects):
            if not isinstance(solid, Solid):
                raise InputError(f"r-buffer: object {name!r} is not a Solid")
            v, f = solid.triangles()
            if len(f) == 0:
                continue
            verts.append(v)
            faces.append(f + offset)
            owner.append(np.full(len(f), k, np.int16))
            hulls.append(_hull_vertices(v))
            offset += len(v)
        if not faces:
            raise InputError("r-buffer: every object is empty")
        V = np.vstack(verts)
        F = np.vstack(faces)
        e1, e2 = V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]
        n = np.cross(e1, e2)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        self._normals = np.ascontiguousarray(n)
        self._offsets = np.einsum("ij,ij->i", n, V[F[:, 0]])
        self._face_object = np.concatenate(owner)
        self._bounds = np.stack([V.min(axis=0), V.max(axis=0)])
        if len(hulls) > _MAX_HULLS:  # many small objects: one hull for all keeps culling cheap
            hulls = [_hull_vertices(np.vstack(hulls))]
        self._hulls = hulls
        self.cull = bool(cull)
        self._scene = rtcore_scene.EmbreeScene()
        self._mesh = TriangleMesh(self._scene, V.astype(np.float32), F.astype(np.int32))
        self.threads = threads or os.cpu_count() or 1
        self.num_triangles = len(F)

    def _silhouettes(self, pose: Pose):
        return _silhouettes_of(self._hulls, pose, self.cull)

    def cast(self, device: DeviceModel, pose: Pose, max_range: float = np.inf) -> RBufferResult:
        """Cast every beam of ``device`` placed at ``pose``; keep the nearest hit."""
        dirs = device.directions().reshape(-1, 3)
        n = dirs.shape[0]
        R = np.ascontiguousarray(pose.rotation)
        t = np.ascontiguousarray(pose.translation)
        reach = float(max_range) if np.isfinite(max_range) else np.finfo(np.float64).max
        mask = np.empty(n, np.bool_)
        ranges = np.empty(n, np.float32)
        ids = np.empty(n, np.int16)
        inc = np.empty(n, np.float32)
        axes, sines = _beam_tiles(device)
        sil = self._silhouettes(pose)
        cull_beams(dirs, device.cols, _TILE, axes, sines, sil.frames, _DOP, sil.limits, sil.cullable, mask, ranges,
                   ids, inc)
        index = np.flatnonzero(mask)
        chunks = [index[s:s + _CHUNK] for s in range(0, len(index), _CHUNK)]
        origins = np.broadcast_to(t.astype(np.float32), (_CHUNK, 3)).copy()

        def work(idx):
            d = np.empty((len(idx), 3), np.float32)
            model_beams(dirs, R, idx, d)
            prim = self._scene.run(origins[: len(idx)], d)  # nearest triangle per ray, -1 = miss
            record_hits(idx, prim, dirs, R, t, self._normals, self._offsets, self._face_object, reach,
                        ranges, ids, inc)

        if self.threads > 1 and len(chunks) > 1:
            list(_pool(self.threads).map(work, chunks))
        else:
            for c in chunks:
                work(c)
        shape = device.shape
        return RBufferResult(ranges.reshape(shape), ids.reshape(shape), inc.reshape(shape))


    # -- rays that are not a device's beams (the triangulation sensor's) ----------------------
    def first_hits(self, origins, directions, reach=None):
        """The nearest hit along each ray: ``(t, face)``.

        Parameters
        ----------
        origins, directions : (N, 3) float, scene units, modeling frame
            Directions need not be unit; ``t`` is in units of their length.
        reach : (N,) float or None
            Hits at or beyond it are misses (default: none).

        Returns
        -------
        t : (N,) float64; NaN = no hit
            Solved again in float64 against the hit triangle's plane, as :meth:`cast` does.
        face : (N,) int64; -1 = no hit
            Index into :attr:`face_normals` and :attr:`face_objects`.
        """
        o = np.ascontiguousarray(origins, np.float64).reshape(-1, 3)
        d = np.ascontiguousarray(directions, np.float64).reshape(-1, 3)
        n = len(o)
        t = np.full(n, np.nan)
        face = np.full(n, -1, np.int64)
        if n == 0:
            return t, face
        prim = np.empty(n, np.int64)
        for s in range(0, n, _CHUNK * 8):
            prim[s:s + _CHUNK * 8] = self._scene.run(o[s:s + _CHUNK * 8].astype(np.float32),
                                                     d[s:s + _CHUNK * 8].astype(np.float32))
        hit = prim >= 0
        f = prim[hit]
        nd = np.einsum("ij,ij->i", self._normals[f], d[hit])
        with np.errstate(divide="ignore", invalid="ignore"):
            tt = (self._offsets[f] - np.einsum("ij,ij->i", self._normals[f], o[hit])) / nd
        ok = np.isfinite(tt) & (tt > 0)
        if reach is not None:
            ok &= tt < np.broadcast_to(np.asarray(reach, np.float64), (n,))[hit]
        idx = np.flatnonzero(hit)[ok]
        t[idx] = tt[ok]
        face[idx] = f[ok]
        return t, face

    def blocked(self, origins, targets, margin: float):
        """(N,) bool: True where a surface lies on the segment from each origin to its target,
        stopping ``margin`` (scene units) short of both ends (a point on a surface does not
        hide itself)."""
        o = np.ascontiguousarray(origins, np.float64).reshape(-1, 3)
        q = np.ascontiguousarray(targets, np.float64).reshape(-1, 3)
        v = q - o
        length = np.linalg.norm(v, axis=1)
        out = np.zeros(len(o), bool)
        live = length > 2 * margin
        if not live.any():
            return out
        u = v[live] / length[live, None]
        start = (o[live] + margin * u).astype(np.float32)
        res = self._scene.run(start, u.astype(np.float32), query="OCCLUDED",
                              dists=(length[live] - 2 * margin).astype(np.float32))
        out[live] = np.asarray(res) >= 0
        return out

    @property
    def face_normals(self) -> np.ndarray:
        """(F, 3) float64 unit outward normals of the scene's triangles (read-only)."""
        a = self._normals.view()
        a.flags.writeable = False
        return a

    @property
    def face_objects(self) -> np.ndarray:
        """(F,) int16: the object index of each triangle."""
        a = self._face_object.view()
        a.flags.writeable = False
        return a

    @property
    def bounds(self) -> np.ndarray:
        """(2, 3) float64: the scene's axis-aligned box, modeling frame."""
        return self._bounds.copy()


#: Beams are culled a tile of _TILE x _TILE at a time before one by one.
_TILE = 8


def _beam_tiles(device: DeviceModel):
    """Per tile of beams: a unit axis and the sine of a cone half-angle holding them all (the
    device's own cones, cached on it; a little wider, so that rounding never culls a beam)."""
    axes, angles = device.beam_cones(_TILE)
    return np.ascontiguousarray(axes), np.ascontiguousarray(np.sin(angles) * (1 + 1e-6) + 1e-12)


_POOLS: dict[int, ThreadPoolExecutor] = {}


def _pool(threads: int) -> ThreadPoolExecutor:
    """A long-lived pool per thread count: starting threads for every view costs more than it should."""
    pool = _POOLS.get(threads)
    if pool is None:
        pool = _POOLS[threads] = ThreadPoolExecutor(threads, thread_name_prefix="crossview-rbuffer")
    return pool


#: Above this many objects, culling uses one hull around all of them.
_MAX_HULLS = 16  # also the width of the cull kernel's per-tile bit set (< 64)
#: Directions of the polygon that bounds each object's silhouette (a 16-sided k-DOP).
_DOP = np.column_stack([np.cos(np.arange(16) * np.pi / 8), np.sin(np.arange(16) * np.pi / 8)])
#: Beams further than this from the silhouette's centre direction are not culled (gnomonic
#: projection gets ill-conditioned towards 90 degrees).
_MAX_CULL_ANGLE = np.radians(80.0)


def _hull_vertices(v: np.ndarray) -> np.ndarray:
    """Points whose silhouette is the object's: the convex hull's vertices, or all for small meshes."""
    from scipy.spatial import ConvexHull, QhullError

    if len(v) <= 2000:  # projecting them all per view is cheaper than qhull once
        return v
    try:
        return v[ConvexHull(v).vertices]
    except (QhullError, ValueError):  # flat or degenerate: every vertex bounds it
        return v


class _Silhouettes(NamedTuple):
    """Each object's silhouette cone seen from one pose, for the beam culling kernel."""

    frames: np.ndarray  # (K, 3, 3) rows e1, e2, e3 (e3 towards the hull's centre), device frame
    limits: np.ndarray  # (K, len(_DOP)) support of the gnomonic hull along each _DOP direction
    cullable: np.ndarray  # (K,) bool; False: cast every beam at this object


def _silhouettes_of(hulls, pose: Pose, cull: bool) -> _Silhouettes:
    K = len(hulls)
    frames = np.zeros((K, 3, 3))
    limits = np.zeros((K, len(_DOP)))
    cullable = np.zeros(K, np.bool_)
    for k, h in enumerate(hulls):
        x = pose.apply_inverse(h)  # hull vertices in the device frame
        c = x.mean(axis=0)
        nc = np.linalg.norm(c)
        if not cull or nc == 0:
            continue
        e3 = c / nc
        cos_to_axis = (x @ e3) / np.linalg.norm(x, axis=1)
        if cos_to_axis.min() <= np.cos(_MAX_CULL_ANGLE):
            continue  # the sensor is inside or too near the hull: cast every beam
        e1 = np.cross(e3, np.eye(3)[int(np.argmin(np.abs(e3)))])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(e3, e1)
        w = x @ e3
        g = np.column_stack([x @ e1, x @ e2]) / w[:, None]
        lim = (g @ _DOP.T).max(axis=0)
        # Pad for float32 rounding of the rays Embree casts (about 1e-7 rad).
        limits[k] = lim + 1e-6 * (1.0 + np.abs(g).max())
        frames[k] = np.stack([e1, e2, e3])
        cullable[k] = True
    return _Silhouettes(frames, limits, cullable)
