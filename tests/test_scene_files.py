"""Scene files: the seed example as written, the schema's options, and every kind of mistake."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

import crossview as cv
from crossview.scene.schema import parse_scene

SEED = Path(__file__).parent.parent / "examples" / "seed.toml"


def seed_data():
    return tomllib.loads(SEED.read_text())


def test_seed_example_loads_as_written(seed_scene):
    assert seed_scene.units == "mm"
    assert [n for n, _ in seed_scene.objects] == ["cone", "block"]
    assert [s.name for s in seed_scene.sensors] == ["view1", "view2", "view3"]
    s = seed_scene.sensors[0]
    assert s.device.shape == (512, 512) and s.device.alpha == (-12.0, 12.0) and s.device.beta == (-14.0, 14.0)
    assert np.allclose(s.pose.translation, [0.0, 281.91, 122.61])
    # The union's volume: cone plus block minus their overlap (the cone's lowest 20 mm).
    cone = seed_scene.objects[0][1]
    block = seed_scene.objects[1][1]
    overlap = (cone & block).volume
    assert np.isclose(seed_scene.solid.volume, cone.volume + block.volume - overlap, rtol=1e-9)
    views = seed_scene.scan()
    assert [v.name for v in views] == ["view1", "view2", "view3"]
    assert all(v.valid.sum() > 50000 for v in views)


def with_change(path, value=None, delete=False):
    """The seed data with one key set (or deleted); path is a list of keys/indices."""
    d = seed_data()
    node = d
    for k in path[:-1]:
        node = node[k]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


BAD = [
    (["object", 0, "radius_bottom"], -5.0, "radius_bottom"),
    (["object", 0, "radius_botom"], 5.0, "radius_botom: unknown key"),
    (["object", 0, "height"], "tall", "height: expected a finite number"),
    (["object", 0, "height"], 0.0, "height: must be positive"),
    (["object", 1, "size"], [1.0, 2.0], "size: expected 3 finite numbers"),
    (["object", 1, "size"], [1.0, -2.0, 3.0], "size"),
    (["object", 1, "shape"], "blob", "shape: 'blob' is not one of"),
    (["sensor", 0, "rows"], 0, "rows: must be a positive integer"),
    (["sensor", 0, "rows"], 12.5, "rows: expected an integer"),
    (["sensor", 0, "look_at"], [0.0, 281.91, 122.61], "look_at: equals position"),
    (["sensor", 0, "up"], [0.0, -281.91, -102.61], "up: parallel to the view direction"),
    (["sensor", 0, "type"], "lidar", "type: 'lidar' is not one of spherical, pinhole"),
    (["sensor", 0, "alpha"], [10.0, 10.0], "alpha: first and last must differ"),
    (["sensor", 0, "alpha"], [-95.0, 10.0], "alpha: angles must lie strictly between"),
    (["sensor", 0, "beta"], [-185.0, 10.0], "beta: angles must lie between -180 and 180"),
    (["sensor", 0, "max_range"], -1.0, "max_range: must be positive"),
    (["sensor", 0, "noise"], {"sigma": -0.1}, "noise.sigma: must not be negative"),
    (["sensor", 0, "noise"], {"sigam": 0.1}, "noise.sigam: unknown key"),
    (["sensor", 1, "name"], "view1", "'view1' is used twice"),
    (["units"], "furlong", "units: 'furlong' is not one of"),
    (["colour"], "red", "colour: unknown key"),
]


@pytest.mark.parametrize("path,value,message", BAD, ids=[m.split(":")[0] for *_, m in BAD])
def test_bad_values_name_their_key(path, value, message):
    with pytest.raises(cv.SceneError) as err:
        parse_scene(with_change(path, value))
    assert message in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("path,key", [(["object", 0, "height"], "height: missing"),
                                      (["sensor", 0, "cols"], "cols: missing"),
                                      (["sensor", 0, "look_at"], "look_at: missing"),
                                      (["object", 1, "name"], "name: missing")])
def test_missing_keys_are_named(path, key):
    with pytest.raises(cv.SceneError, match=key):
        parse_scene(with_change(path, delete=True))


def test_errors_say_which_object_or_sensor():
    with pytest.raises(cv.SceneError, match=r"object\[0\] 'cone'\.radius_top"):
        parse_scene(with_change(["object", 0, "radius_top"], -1.0))
    with pytest.raises(cv.SceneError, match=r"sensor\[2\] 'view3'\.rows"):
        parse_scene(with_change(["sensor", 2, "rows"], -3))


def scene_from(text, tmp_path=None):
    return parse_scene(tomllib.loads(text), tmp_path or Path("."))


def test_booleans_transforms_and_options(tmp_path):
    units, objects, sensors = scene_from("""
units = "mm"
[[object]]
name = "plate"
shape = "box"
center = [0, 0, 0]
size = [100, 100, 10]
[[object]]
name = "hole"
shape = "cylinder"
base = [0, 0, -10]
axis = [0, 0, 1]
height = 30
radius = 20
[[object]]
name = "flange"
shape = "difference"
operands = ["plate", "hole"]
translation = [0, 0, 5]
rotation = { axis = [0, 0, 1], angle = 90 }
[[object]]
name = "egg"
shape = "ellipsoid"
center = [0, 0, 0]
radii = [10, 20, 30]
scale = 2
translation = [200, 0, 0]
[[object]]
name = "oval"
shape = "cone"
base = [0, 0, 0]
axis = [1, 0, 0]
height = 40
radius_bottom = [10, 5]
radius_top = 0
rotation = { euler = [0, 0, 45], order = "xyz" }
translation = [0, 300, 0]
[[sensor]]
name = "cam"
type = "pinhole"
position = [0, -300, 100]
rotation = { quaternion = [0.7071067811865476, -0.7071067811865476, 0, 0] }
rows = 48
cols = 64
fov_x = 60
max_range = 1000
noise = { sigma = 0.1, sigma_proportional = 1e-4, dropout = 0.01, seed = 9 }
""")
    names = [n for n, _ in objects]
    assert names == ["flange", "egg", "oval"]  # operands are not objects of their own
    flange = objects[0][1]
    assert np.isclose(flange.volume, 100 * 100 * 10 - np.pi * 20 ** 2 * 10, rtol=1e-3)
    assert np.allclose(flange.bounds, [[-50, -50, 0], [50, 50, 10]])
    egg = objects[1][1]
    assert np.isclose(egg.volume, 4 / 3 * np.pi * 20 * 40 * 60, rtol=1e-3)
    assert np.allclose(egg.bounds[0], [180, -40, -60], atol=1e-6)
    oval = objects[2][1]
    assert np.isclose(oval.volume, np.pi * 10 * 5 * 40 / 3, rtol=1e-3)
    cam = sensors[0]
    assert cam.device.type == "pinhole" and cam.max_range == 1000.0 and cam.noise.seed == 9
    # The quaternion turns the camera's boresight (device z) to look along world +y.
    assert np.allclose(cam.pose.rotation[:, 2], [0, 1, 0], atol=1e-9)


@pytest.mark.parametrize("text,message", [
    ('[[object]]\nname="u"\nshape="union"\noperands=["u","v"]', "cannot be its own operand"),
    ('[[object]]\nname="u"\nshape="union"\noperands=["x","y"]', "no object named 'x'"),
    ('[[object]]\nname="u"\nshape="union"\noperands=["a"]\n[[object]]\nname="a"\nshape="sphere"\ncenter=[0,0,0]\nradius=1',
     "at least two object names"),
    ('[[object]]\nname="a"\nshape="sphere"\ncenter=[0,0,0]\nradius=1\n'
     '[[object]]\nname="u"\nshape="union"\noperands=["a","b"]\n[[object]]\nname="b"\nshape="union"\noperands=["a","u"]',
     "already an operand"),
    ('[[object]]\nname="t"\nshape="torus"\ncenter=[0,0,0]\naxis=[0,0,1]\nmajor_radius=5\nminor_radius=6',
     "minor_radius: must be less than major_radius"),
    ('[[object]]\nname="s"\nshape="sphere"\ncenter=[0,0,0]\nradius=1\nrotation={axis=[0,0,0], angle=3}',
     "rotation.axis: must not be zero"),
    ('[[object]]\nname="s"\nshape="sphere"\ncenter=[0,0,0]\nradius=1\nrotation={axis=[0,0,1]}',
     "rotation.angle: missing"),
    ('[[object]]\nname="s"\nshape="sphere"\ncenter=[0,0,0]\nradius=1\nscale=-2', "scale: must be positive"),
    ('[[object]]\nname="m"\nshape="mesh"\nfile="nope.stl"', "nope.stl: mesh file not found"),
    ('[[object]]\nname="s"\nshape="sphere"\ncenter=[0,0,0]\nradius=1\n[[sensor]]\nname="c"\ntype="pinhole"\n'
     'position=[0,0,5]\nlook_at=[0,0,0]\nup=[0,1,0]\nrows=4\ncols=4\nfov_x=200', "fov_x: must be below 180"),
    ("units = 'mm'", "needs at least one [[object]]"),
])
def test_more_mistakes(text, message):
    with pytest.raises(cv.CrossviewError) as err:
        scene_from(text)
    assert message in str(err.value)


def test_load_scene_file_errors(tmp_path):
    with pytest.raises(cv.FileFormatError, match="scene file not found"):
        cv.load_scene(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("units = \n")
    with pytest.raises(cv.SceneError, match="bad.toml: not valid TOML"):
        cv.load_scene(bad)


def test_mesh_object_relative_to_scene_file(tmp_path):
    import trimesh

    trimesh.creation.box(extents=(10, 20, 30)).export(tmp_path / "part.stl")
    (tmp_path / "s.toml").write_text('[[object]]\nname="p"\nshape="mesh"\nfile="part.stl"\n')
    scene = cv.load_scene(tmp_path / "s.toml")
    assert np.isclose(scene.solid.volume, 6000.0)
