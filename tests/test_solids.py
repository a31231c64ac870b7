"""Solids: tessellation error, exact properties, sections, Booleans and mesh files."""

import numpy as np
import pytest

import crossview as cv

PI = np.pi


def surface_deviation(solid, distance):
    """Largest distance of vertices and face centroids from an ideal surface (signed-distance function)."""
    v, f = solid.triangles()
    pts = np.vstack([v, v[f].mean(axis=1), (v[f[:, 0]] + v[f[:, 1]]) / 2])
    return np.abs(distance(pts)).max()


def _cone_side_distance(p, r0, r1, h):
    """Distance to the lateral surface of a truncated cone about +z (end faces count as 0)."""
    rho, z = np.hypot(p[:, 0], p[:, 1]), p[:, 2]
    side = np.array([r1 - r0, h]) / np.hypot(r1 - r0, h)
    normal = np.array([side[1], -side[0]])
    d = (rho - r0) * normal[0] + z * normal[1]
    on_end = (np.abs(z) < 1e-9) | (np.abs(z - h) < 1e-9)
    return np.where(on_end, 0.0, d)


@pytest.mark.parametrize("make,size,dist", [
    (lambda: cv.sphere([1, 2, 3], 50), 100, lambda p: np.linalg.norm(p - [1, 2, 3], axis=1) - 50),
    (lambda: cv.torus([0, 0, 0], [0, 0, 1], 40, 10), 100,
     lambda p: np.hypot(np.hypot(p[:, 0], p[:, 1]) - 40, p[:, 2]) - 10),
    (lambda: cv.cylinder([0, 0, 0], [0, 0, 1], 30, 45), 90,
     lambda p: np.where((p[:, 2] > 1e-9) & (p[:, 2] < 30 - 1e-9), np.hypot(p[:, 0], p[:, 1]) - 45, 0.0)),
    (lambda: cv.cone([0, 0, 0], [0, 0, 1], 60, 40, 20), 80, lambda p: _cone_side_distance(p, 40, 20, 60)),
])
def test_tessellation_error_under_1e4_of_size(make, size, dist):
    solid = make()
    assert surface_deviation(solid, dist) <= 1e-4 * size


def test_tolerance_is_configurable():
    coarse = cv.sphere([0, 0, 0], 10, relative_tolerance=1e-2)
    fine = cv.sphere([0, 0, 0], 10)
    assert coarse.num_triangles < fine.num_triangles / 20
    assert surface_deviation(coarse, lambda p: np.linalg.norm(p, axis=1) - 10) <= 0.2


@pytest.mark.parametrize("solid,volume,area", [
    (cv.box([0, 0, 0], [10, 20, 30]), 6000.0, 2 * (200 + 300 + 600)),
    (cv.sphere([0, 0, 0], 20), 4 / 3 * PI * 8000, 4 * PI * 400),
    (cv.ellipsoid([0, 0, 0], [10, 20, 30]), 4 / 3 * PI * 6000, None),
    (cv.cylinder([0, 0, 0], [1, 1, 0], 50, 10), PI * 100 * 50, 2 * PI * 10 * 50 + 2 * PI * 100),
    (cv.cone([0, 0, 0], [0, 0, 1], 60, 40, 20), PI * 60 / 3 * (1600 + 800 + 400), None),
    (cv.cone([0, 0, 0], [0, 0, 1], 30, [20, 10], [10, 5]), PI * 30 / 3 * (200 + 50 + 100), None),
    (cv.torus([0, 0, 0], [0, 1, 0], 30, 8), 2 * PI ** 2 * 30 * 64, 4 * PI ** 2 * 30 * 8),
])
def test_volume_and_area_match_the_ideal_shape(solid, volume, area):
    assert np.isclose(solid.volume, volume, rtol=1e-3)
    if area is not None:
        assert np.isclose(solid.surface_area, area, rtol=1e-3)


def test_primitive_placement():
    c = cv.cylinder([10, 0, 0], [0, 1, 0], 30, 5)
    assert np.allclose(c.bounds, [[5, 0, -5], [15, 30, 5]], atol=1e-9)
    down = cv.cone([0, 0, 0], [0, 0, -1], 10, 4, 0)
    assert np.allclose(down.bounds, [[-4, -4, -10], [4, 4, 0]], atol=1e-9)
    apex_down = cv.cone([0, 0, 0], [0, 0, 1], 10, 0, 4)  # apex at the base
    sec = apex_down.section(cv.Plane([0, 0, 5], [0, 0, 1]))
    assert np.isclose(sec.area, PI * 4, rtol=2e-3)


def test_sections_against_analytic():
    sphere = cv.sphere([0, 0, 0], 30)
    sec = sphere.section(cv.Plane([0, 0, 18], [0, 0, 1]))
    assert np.isclose(sec.area, PI * (900 - 324), rtol=1e-3)
    # An oblique plane through the centre of a sphere gives a great circle.
    sec = sphere.section(cv.Plane([0, 0, 0], [1, 2, 3]))
    assert np.isclose(sec.area, PI * 900, rtol=1e-3)
    # A torus cut through its axis gives two discs; cut across, an annulus (a polygon with a hole).
    torus = cv.torus([0, 0, 0], [0, 0, 1], 30, 8)
    sec = torus.section(cv.Plane([0, 0, 0], [0, 1, 0]))
    assert len(sec.geoms) == 2 and np.isclose(sec.area, 2 * PI * 64, rtol=1e-3)
    sec = torus.section(cv.Plane([0, 0, 0], [0, 0, 1]))
    assert len(sec.geoms) == 1 and len(sec.geoms[0].interiors) == 1
    assert np.isclose(sec.area, PI * (38 ** 2 - 22 ** 2), rtol=1e-3)
    assert cv.box([0, 0, 0], [1, 1, 1]).section(cv.Plane([0, 0, 5], [0, 0, 1])).is_empty


def test_section_coordinates_follow_the_plane_frame():
    b = cv.box([10, 20, 5], [4, 2, 2])
    plane = cv.Plane([0, 0, 5], [0, 0, 1])
    assert np.allclose(plane.u, [1, 0, 0]) and np.allclose(plane.v, [0, 1, 0])
    minx, miny, maxx, maxy = b.section(plane).bounds
    assert np.allclose([minx, miny, maxx, maxy], [8, 19, 12, 21])
    tilted = cv.Plane([10, 20, 5], [1, 0, 0])  # u, v span y and z
    sec = b.section(tilted)
    pts3 = tilted.to_3d(np.array(sec.geoms[0].exterior.coords))
    assert np.allclose(pts3[:, 0], 10)
    assert np.allclose([pts3[:, 1].min(), pts3[:, 1].max()], [19, 21])
    assert np.allclose([pts3[:, 2].min(), pts3[:, 2].max()], [4, 6])


def test_booleans():
    a = cv.box([0, 0, 0], [20, 20, 20])
    b = cv.sphere([10, 0, 0], 8)
    assert np.isclose((a | b).volume, 8000 + b.volume / 2, rtol=1e-6)
    assert np.isclose((a - b).volume, 8000 - b.volume / 2, rtol=1e-6)
    assert np.isclose((a & b).volume, b.volume / 2, rtol=1e-6)
    assert np.isclose(cv.union([a, b, cv.box([100, 0, 0], [1, 1, 1])]).volume, 8001 + b.volume / 2, rtol=1e-6)
    with pytest.raises(cv.InputError, match="at least two"):
        cv.union([a])


def test_transforms():
    s = cv.box([0, 0, 0], [2, 4, 6])
    assert np.isclose(s.scaled([2, 1, 1]).volume, 96)
    assert np.allclose(s.translated([1, 2, 3]).bounds, [[0, 0, 0], [2, 4, 6]])
    R = cv.rotation_matrix({"axis": [0, 0, 1], "angle": 90})
    assert np.allclose(s.rotated(R).bounds, [[-2, -1, -3], [2, 1, 3]], atol=1e-9)
    with pytest.raises(cv.InputError, match="scale"):
        s.scaled(0)


@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "off", "glb", "gltf"])
def test_mesh_files(tmp_path, ext):
    import trimesh

    src = trimesh.creation.icosphere(subdivisions=3, radius=10)
    path = tmp_path / f"ball.{ext}"
    if ext == "gltf":
        files = trimesh.Scene(src).export(file_type="gltf")
        for name, data in files.items():
            (tmp_path / ("ball.gltf" if name.endswith(".gltf") else name)).write_bytes(data)
    else:
        src.export(path)
    solid = cv.mesh(path)
    assert np.isclose(solid.volume, src.volume, rtol=1e-5)


def test_bad_mesh_files(tmp_path):
    import trimesh

    open_mesh = trimesh.creation.box()
    open_mesh.update_faces(np.arange(len(open_mesh.faces)) > 0)
    p = tmp_path / "open.stl"
    open_mesh.export(p)
    with pytest.raises(cv.GeometryError, match="open.stl: mesh is not closed"):
        cv.mesh(p)
    junk = tmp_path / "junk.stl"
    junk.write_bytes(b"\x00" * 10)
    with pytest.raises(cv.CrossviewError, match="junk.stl"):
        cv.mesh(junk)


@pytest.mark.parametrize("call,message", [
    (lambda: cv.sphere([0, 0, 0], -1), "radius: must be positive"),
    (lambda: cv.box([0, 0, 0], [1, 0, 1]), "size: edge lengths must be positive"),
    (lambda: cv.cylinder([0, 0, 0], [0, 0, 0], 1, 1), "axis: must not be zero"),
    (lambda: cv.cone([0, 0, 0], [0, 0, 1], 1, 0, 0), "cannot both be zero"),
    (lambda: cv.torus([0, 0, 0], [0, 0, 1], 1, 2), "must be less than major_radius"),
    (lambda: cv.ellipsoid([0, 0, 0], [1, 2]), "radii: expected 3"),
])
def test_impossible_values(call, message):
    with pytest.raises(cv.InputError, match=message):
        call()


def test_slab_between_two_parallel_planes():
    ball = cv.sphere([0, 0, 0], 20)
    part = ball.slab([0, 0, 2], -5.0, 10.0)  # a non-unit normal: heights along the unit normal
    h = lambda z: np.pi * (20 ** 2 * z - z ** 3 / 3)  # noqa: E731  (volume of the ball below height z, from 0)
    assert np.isclose(part.volume, h(10) - h(-5), rtol=1e-3)
    tilted = ball.slab([1, 1, 0], -5.0, 10.0)
    assert np.isclose(tilted.volume, part.volume, rtol=1e-3)  # a sphere does not care which way
    with pytest.raises(cv.InputError, match="slab"):
        ball.slab([0, 0, 1], 3.0, 1.0)
