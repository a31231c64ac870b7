"""The mesh through a model's contours: watertight, size following the contours, branching."""

import numpy as np
import pytest
import shapely
import trimesh

import crossview as cv


def model_of_loops(planes, loops):
    """A complete model whose plane k has the closed curves ``loops[k]`` ((n, 2) arrays)."""
    model = cv.CrossSectionModel(planes)
    state = model.state()
    pts = [q for k in range(len(planes)) for q in loops[k]]
    plane = [k for k in range(len(planes)) for _ in loops[k]]
    offsets = np.r_[0, np.cumsum([len(q) for q in pts])]
    n = int(offsets[-1])
    state.update(offsets=offsets.astype(np.int64), plane=np.array(plane, np.int32),
                 closed=np.ones(len(plane), bool), ends=np.zeros((len(plane), 2), np.int8),
                 pts=np.vstack(pts).astype(np.float32), w=np.ones(n, np.float32), fp=np.full(n, 0.1, np.float16),
                 sig=np.full(n, 0.01, np.float16))
    return cv.CrossSectionModel.from_state(planes, state)


def model_of_slices(solid, planes, spacing=0.5):
    """A model whose contours are the solid's exact slices (outer rings counter-clockwise,
    holes clockwise, a point every ``spacing``): the mesh is checked on exact geometry."""
    loops = []
    for p in planes:
        loops.append([])
        for poly in getattr(solid.section(p), "geoms", []):
            poly = shapely.geometry.polygon.orient(poly, 1.0)
            for ring in [poly.exterior, *poly.interiors]:
                loops[-1].append(shapely.get_coordinates(shapely.segmentize(ring, spacing))[:-1])
    return model_of_loops(planes, loops)


def slab_volume(solid, planes):
    return solid.slab(planes.normal, float(planes.heights.min()), float(planes.heights.max())).volume


def check_mesh(model, mesh, solid, rtol):
    """Watertight, outward, no degenerate face, about two triangles a point, the solid's volume."""
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    assert mesh.area_faces.min() > 0
    assert len(mesh.faces) <= 3 * model.num_points
    assert abs(mesh.volume / slab_volume(solid, model.planes) - 1) < rtol
    # the model's own volume interpolates areas linearly, also where a hole or a branch starts
    # (the cup: the trapezoidal rule is 1.8% low there, the mesh's flat cap exact)
    assert abs(mesh.volume / model.volume - 1) < 0.02
    # its vertices on the planes are the contours themselves: the plane-by-plane cross-section
    on = np.isin(np.round(mesh.vertices[:, 2], 9), np.round(model.planes.heights, 9))
    assert on.sum() == model.num_points


# (name, solid, planes, tolerance on the exact volume, Euler number)
SHAPES = {
    # one block below, two posts above: a loop splits in two (the block's top between two
    # planes is a step no tiling sees: the band from the block to the posts is a taper, -2.5%)
    "fork": (cv.union([cv.box([0, 0, 5], [60, 20, 10]), cv.cylinder([-20, 0, 0], [0, 0, 1], 30, 8),
                       cv.cylinder([20, 0, 0], [0, 0, 1], 30, 8)]),
             cv.ParallelPlanes.from_range([0, 0, 1], 1.0, 29.0, 1.0), 0.03, 2),
    # the posts joined again at the top: split and merge, a handle (genus one)
    "arch": (cv.union([cv.box([0, 0, 5], [60, 20, 10]), cv.cylinder([-20, 0, 0], [0, 0, 1], 30, 8),
                       cv.cylinder([20, 0, 0], [0, 0, 1], 30, 8), cv.box([0, 0, 27], [60, 20, 6])]),
             cv.ParallelPlanes.from_range([0, 0, 1], 1.0, 29.0, 1.0), 0.01, 0),
    # a cup: a hole appears above a solid floor
    "cup": (cv.difference([cv.cylinder([0, 0, 0], [0, 0, 1], 30, 20), cv.cylinder([0, 0, 8], [0, 0, 1], 30, 15)]),
            cv.ParallelPlanes.from_range([0, 0, 1], 1.0, 29.0, 1.0), 0.01, 2),
    # a torus on its side: one loop, two, one again (1:2 and 2:1 branching), genus one
    "ring": (cv.torus([0, 0, 0], [1, 0, 0], 20, 8), cv.ParallelPlanes.from_range([0, 0, 1], -27.5, 27.5, 1.0), 0.03, 0),
}


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_mesh_of_exact_slices(name):
    solid, planes, rtol, euler = SHAPES[name]
    model = model_of_slices(solid, planes)
    assert model.complete
    mesh = model.to_mesh()
    check_mesh(model, mesh, solid, rtol)
    assert mesh.euler_number == euler


@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "glb"])
def test_mesh_stays_watertight_through_files(tmp_path, ext):
    solid, planes, *_ = SHAPES["arch"]
    mesh = model_of_slices(solid, planes).to_mesh()
    path = tmp_path / f"m.{ext}"
    mesh.export(path)
    again = trimesh.load(path, force="mesh")
    assert again.is_watertight and len(again.faces) == len(mesh.faces)
    assert np.isclose(again.volume, mesh.volume, rtol=1e-6)


def test_a_branch_too_small_to_bridge_is_capped():
    """A square of four points below; above, a smaller square and a small triangle beside it
    (both over the square below): the triangle's bridge would get no vertex of the four, so it
    is capped on its plane instead, and the mesh stays watertight."""
    planes = cv.ParallelPlanes.from_range([0, 0, 1], 0.0, 2.0, 1.0)
    square = lambda h: np.array([[-h, -h], [h, -h], [h, h], [-h, h]], float)
    tiny = np.array([[-0.5, 17.0], [0.5, 17.0], [0.0, 18.0]])
    dense = shapely.get_coordinates(shapely.segmentize(shapely.LinearRing(square(15)), 0.5))[:-1]
    model = model_of_loops(planes, [[square(20)], [dense, tiny], [dense, tiny]])
    mesh = model.to_mesh()
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.area_faces.min() > 0
    assert mesh.body_count == 2  # the triangle's prism stands apart, capped at both ends
    prism = 0.5 * 1.0 * 1.0 * 1.0
    frustum = (40 ** 2 + 40 * 30 + 30 ** 2) / 3.0 + 30 ** 2  # the squares' bands (a frustum and a box)
    assert np.isclose(mesh.volume, frustum + prism, rtol=1e-9)


SEED_PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 0.5)


def mid_slice_errors(mesh, model, solid, skip=()):
    """Per band, the largest distance of the mesh's cross-section halfway between two planes
    from the solid's exact slice there, and the largest contour error of the band's planes."""
    heights = model.planes.heights
    mids = 0.5 * (heights[1:] + heights[:-1])
    normal, origin = model.planes.normal, model.planes.origin
    segs = trimesh.intersections.mesh_multiplane(mesh, origin, normal, mids)[0]
    out = []
    for k, (h, seg) in enumerate(zip(mids, segs)):
        if any(abs(h - s) < 0.5 * (heights[k + 1] - heights[k]) for s in skip) or not len(seg):
            continue
        exact = solid.section(cv.Plane(origin + h * normal, normal)).boundary
        band = [shapely.distance(shapely.points(c.points2d), solid.section(model.planes[j]).boundary).max()
                for j in (k, k + 1) for c in model[j]]
        out.append((shapely.distance(shapely.points(seg.reshape(-1, 2)), exact).max(), max(band, default=0.0)))
    return np.array(out)


def test_the_seed_mesh(seed_scene):
    model = cv.CrossSectionModel(SEED_PLANES)
    for v in seed_scene.scan():
        model.update(v)
    mesh = model.to_mesh()
    check_mesh(model, mesh, seed_scene.solid, 0.005)
    assert len(mesh.faces) < 2.01 * model.num_points
    # between the planes the surface follows the object (the block's top at z = 20 is a step
    # no interpolation between z = 19.75 and 20.25 can follow)
    err = mid_slice_errors(mesh, model, seed_scene.solid, skip=[20.0])
    assert len(err) == len(SEED_PLANES) - 2 and err[:, 0].max() < 0.2


def test_the_open_mesh_of_an_incomplete_model(seed_scene):
    model = cv.CrossSectionModel(SEED_PLANES)
    for v in seed_scene.scan()[:2]:
        model.update(v)
    assert not model.complete
    with pytest.raises(cv.InputError, match="incomplete.*open=True"):
        model.to_mesh()
    mesh = model.to_mesh(open=True)
    edges = np.sort(mesh.edges, axis=1)
    _, uses = np.unique(edges, axis=0, return_counts=True)
    assert uses.max() == 2 and (uses == 1).sum() > 0  # a surface with boundaries (the gaps)
    assert mesh.area_faces.min() > 0 and len(mesh.faces) <= 3 * model.num_points
    on = np.isin(np.round(mesh.vertices[:, 2], 9), np.round(SEED_PLANES.heights, 9))
    assert 0.99 * model.num_points < on.sum() <= model.num_points  # (a curve beside nothing has no strip)
    # the strips join curves that run side by side: halfway between two planes the surface is
    # as close to the object as the contours themselves are
    err = mid_slice_errors(mesh, model, seed_scene.solid, skip=[20.0])
    assert np.all(err[:, 0] <= err[:, 1] + 0.1)
    # what it covers is the seen part of the object's side, no more
    solid = seed_scene.solid.slab([0, 0, 1], 0.25, 59.75)
    side = solid.surface_area - sum(seed_scene.solid.section(SEED_PLANES[k]).area for k in (0, -1))
    assert 0.5 * model.completeness * side < mesh.area < side
