"""Files for other tools: each format read back by the library its users open it with."""

import json
from importlib import resources
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import trimesh

import crossview as cv
from crossview.cli.main import main

SCHEMAS = Path(str(resources.files("crossview") / "schemas"))  # (as installed: the wheel ships them)
PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 0.25, 59.75, 2.0)


@pytest.fixture(scope="module")
def models(seed_scene):
    """The seed after two views (incomplete) and after three (complete)."""
    out = []
    model = cv.CrossSectionModel(PLANES)
    for v in seed_scene.scan():
        model.update(v)
        out.append(cv.CrossSectionModel.from_state(PLANES, model.state()))
    return out[1], out[2]


@pytest.mark.parametrize("ext", [".stl", ".obj", ".ply", ".glb", ".gltf", ".off"])
def test_meshes_round_trip_watertight(models, tmp_path, ext):
    model = models[1]
    path = cv.write_mesh(model, tmp_path / f"m{ext}")
    mesh = trimesh.load(path, force="mesh")
    assert mesh.is_watertight and len(mesh.faces) == len(model.to_mesh().faces)
    assert len(mesh.faces) <= 3 * model.num_points
    assert np.isclose(mesh.volume, model.to_mesh().volume, rtol=1e-6)


def test_meshes_round_trip_through_open3d(models, tmp_path):
    o3d = pytest.importorskip("open3d")
    for ext in (".stl", ".ply", ".obj"):
        path = cv.write_mesh(models[1], tmp_path / f"m{ext}")
        mesh = o3d.io.read_triangle_mesh(str(path))
        if ext == ".stl":  # STL stores triangles alone: Open3D keeps every corner apart
            mesh.merge_close_vertices(1e-6)  # (mm; contour points lie far further apart)
        assert mesh.is_watertight() and mesh.is_edge_manifold() and mesh.is_vertex_manifold(), ext


def test_incomplete_mesh_needs_open(models, tmp_path):
    with pytest.raises(cv.ModelIncompleteError, match="incomplete"):
        cv.write_mesh(models[0], tmp_path / "m.stl")
    assert not (tmp_path / "m.stl").exists()
    mesh = trimesh.load(cv.write_mesh(models[0], tmp_path / "m.ply", open=True))
    assert not mesh.is_watertight and len(mesh.faces) > models[0].num_points


def test_points_round_trip_with_what_the_model_knows(models, tmp_path):
    laspy = pytest.importorskip("laspy")
    model = models[0]
    pts = cv.model_points(model)
    assert len(pts) == model.num_points and np.all(pts["sigma"] > 0) and np.all(pts["weight"] > 0)
    xyz = np.column_stack([pts["x"], pts["y"], pts["z"]])
    assert np.allclose(xyz[:, 2], PLANES.heights[pts["plane"]])
    cloud = trimesh.load(cv.write_points(model, tmp_path / "p.ply"))
    assert cloud.vertices.dtype == np.float64 and np.array_equal(cloud.vertices, xyz)
    ply = cloud.metadata["_ply_raw"]["vertex"]["data"]
    assert np.array_equal(ply["sigma"], pts["sigma"]) and np.array_equal(ply["plane"], pts["plane"])
    text = np.loadtxt(cv.write_points(model, tmp_path / "p.xyz"))
    assert np.array_equal(text, xyz)  # float64 written to the digit
    table = np.genfromtxt(cv.write_points(model, tmp_path / "p.csv"), delimiter=",", names=True)
    assert np.array_equal(table["x"], pts["x"]) and np.array_equal(table["sigma"].astype(np.float32), pts["sigma"])
    assert np.array_equal(table["plane"], pts["plane"])
    for ext in (".las", ".laz"):
        las = laspy.read(cv.write_points(model, tmp_path / f"p{ext}"))
        back = np.column_stack([las.x, las.y, las.z])
        assert len(back) == len(xyz) and np.abs(back - xyz).max() <= las.header.scales.max()
        assert las.header.scales.max() < 1e-3 * pts["sigma"].min()
        assert np.array_equal(np.asarray(las.sigma), pts["sigma"]) and np.array_equal(np.asarray(las.plane), pts["plane"])


def test_contours_in_each_format(models, tmp_path):
    ezdxf = pytest.importorskip("ezdxf")
    jsonschema = pytest.importorskip("jsonschema")
    model = models[0]
    doc = json.loads(cv.write_contours(model, tmp_path / "c.json").read_text())
    jsonschema.validate(doc, json.loads((SCHEMAS / "contours.schema.json").read_text()))
    gaps = model.gaps()
    assert doc["version"] == 2 and sum(len(p["gaps"]) for p in doc["planes"]) == len(gaps) > 0
    for p, plane in zip(doc["planes"], PLANES):
        u, v, o = (np.array(p[k]) for k in ("u", "v", "origin"))
        assert np.isclose(np.dot(u, v), 0) and np.allclose(np.cross(u, v), p["normal"])
        for c, mine in zip(p["curves"], model[p["index"]]):
            q = np.array(c["points"])
            assert np.allclose(q, plane.to_3d(mine.points2d)) and np.allclose(o + np.outer(mine.points2d[:, 0], u)
                                                                            + np.outer(mine.points2d[:, 1], v), q)
            assert c["ends"] == list(mine.end_reasons)
    # DXF: a layer per plane with curves, a 3-D polyline per curve, gaps on their layer
    dxf = ezdxf.readfile(cv.write_contours(model, tmp_path / "c.dxf"))
    msp = dxf.modelspace()
    polys = msp.query("POLYLINE")
    assert len(polys) == sum(len(model[k]) for k in range(len(model)))
    assert len(msp.query("LINE")) == len(gaps) and dxf.units == 4  # millimetres
    first = [pl for pl in polys if pl.dxf.layer == "PLANE_0000"]
    assert len(first) == len(model[0])
    assert np.allclose([tuple(v.dxf.location) for v in first[0].vertices], model[0][0].points)
    # SVG: a panel per plane, a polyline or polygon per curve, a dashed line per gap
    svg = ET.parse(cv.write_contours(model, tmp_path / "c.svg")).getroot()
    ns = {"s": "http://www.w3.org/2000/svg"}
    assert len(svg.findall("s:g", ns)) == len(PLANES)
    assert len(svg.findall(".//s:polyline", ns)) + len(svg.findall(".//s:polygon", ns)) == len(polys)
    assert len(svg.findall(".//s:line[@stroke-dasharray]", ns)) == len(gaps)
    # CSV: a row per plane; areas and gap lengths as the model has them
    complete = models[1]
    rows = np.genfromtxt(cv.write_contours(complete, tmp_path / "c.csv"), delimiter=",", names=True, dtype=None,
                         encoding="utf-8")
    assert len(rows) == len(PLANES)
    assert np.allclose(rows["area"], [complete.area(k) for k in range(len(PLANES))])
    assert np.allclose(rows["height"], PLANES.heights) and np.all(rows["gap_length"] == 0)
    # a disc's centroid is its centre: the cone's top planes (above the block) centre on the axis
    top = rows[rows["height"] > 25]
    assert np.allclose(top["centroid_x"], 0, atol=0.02) and np.allclose(top["centroid_y"], 0, atol=0.02)


def test_version_1_contours_still_read(models, tmp_path):
    doc = json.loads(cv.write_contours(models[0], tmp_path / "c.json").read_text())
    doc["version"] = 1
    for p in doc["planes"]:
        for k in ("u", "v", "completeness", "gaps"):
            del p[k]
        for c in p["curves"]:
            del c["ends"]
    (tmp_path / "old.json").write_text(json.dumps(doc))
    old = cv.read_contours(tmp_path / "old.json")
    assert old["version"] == 2 and old["planes"][0]["gaps"] is None and old["planes"][0]["curves"][0]["ends"] == []
    (tmp_path / "bad.json").write_text(json.dumps({"format": "crossview-contours", "version": 7}))
    with pytest.raises(cv.FileFormatError, match="bad.json: contours version 7"):
        cv.read_contours(tmp_path / "bad.json")


@pytest.mark.parametrize("writer, name, words", [
    (cv.write_mesh, "m.3mf", "a mesh cannot be written as '.3mf'; valid: .stl, .obj"),
    (cv.write_points, "p.e57", "points cannot be written as '.e57'; valid: .ply, .xyz, .csv, .las, .laz"),
    (cv.write_contours, "c.txt", "contours cannot be written as '.txt'; valid: .json, .dxf, .svg, .csv"),
    (cv.write_contours, "contours", "without extension"),
])
def test_unknown_extensions_are_refused_with_the_list(models, tmp_path, writer, name, words):
    with pytest.raises(cv.InputError, match=words.replace(".", r"\.").replace("(", r"\(")):
        writer(models[1], tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_cli_exports_are_independent(models, tmp_path, capsys):
    from crossview.database import ModelDatabase

    db_path = tmp_path / "m.db"
    with ModelDatabase.create(db_path, PLANES) as db:
        for v in cv.load_scene(Path(__file__).parent.parent / "examples" / "seed.toml").scan()[:2]:
            db.add(v)
    capsys.readouterr()
    # an incomplete model: the mesh is refused (status 3), the contours and points still written
    code = main(["export", str(db_path), "--contours", str(tmp_path / "c.dxf"), "--mesh", str(tmp_path / "m.stl"),
                 "--points", str(tmp_path / "p.laz"), "--json"])
    out, err = capsys.readouterr()
    report = json.loads(out)
    assert code == 3 and [w["kind"] for w in report["written"]] == ["contours", "points"]
    assert report["not_written"][0]["file"] == str(tmp_path / "m.stl") and "incomplete" in err
    assert (tmp_path / "c.dxf").is_file() and (tmp_path / "p.laz").is_file() and not (tmp_path / "m.stl").exists()
    assert main(["export", str(db_path), "--mesh", str(tmp_path / "m.glb"), "--open", "-q"]) == 0
    assert capsys.readouterr().out == ""
    # a wrong extension is a user error found before anything is written
    assert main(["export", str(db_path), "--contours", str(tmp_path / "x.json"), "--points", str(tmp_path / "x.las2")]) == 2
    assert "valid: .ply" in capsys.readouterr().err and not (tmp_path / "x.json").exists()
