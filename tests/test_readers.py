"""Readers of scanners' files: PLY range grids (binary and ASCII), Stanford .conf poses, damaged files."""

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

import crossview as cv
from crossview.cli.main import main
from crossview.rangeimage.readers import read_conf, read_ply_grid
from crossview.rangeimage.readers.ply import cyberware_viewpoint
from conftest import spherical_sensor

BUNNY = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "stanford-bunny"
needs_bunny = pytest.mark.skipif(not (BUNNY / "bun.conf").is_file(),
                                 reason=f"Stanford bunny data not found at {BUNNY} (../shared/data)")
PLANES = cv.ParallelPlanes.from_range([0, 0, 1], -25.0, 25.0, 5.0)


@pytest.fixture(scope="module")
def view():
    sensor = spherical_sensor([0.0, -200.0, 40.0], [0, 0, 0], rows=80, cols=96, alpha=(-10, 10), beta=(-12, 12))
    return cv.Scene([("ball", cv.sphere([0, 0, 0], 30))], [sensor]).scan()[0]


def ascii_ply(view, path):
    pts = view.points("device")
    valid = view.valid.reshape(-1)
    xyz = pts.reshape(-1, 3)[valid]
    index = np.cumsum(valid) - 1
    lines = ["ply", "format ascii 1.0", f"obj_info num_cols {view.shape[1]}", f"obj_info num_rows {view.shape[0]}",
             f"element vertex {len(xyz)}", "property float x", "property float y", "property float z",
             f"element range_grid {valid.size}", "property list uchar int vertex_indices", "end_header"]
    lines += [f"{x:.7g} {y:.7g} {z:.7g}" for x, y, z in xyz]
    lines += [f"1 {i}" if v else "0" for v, i in zip(valid, index)]
    Path(path).write_text("\r\n".join(lines) + "\r\n")  # Stanford's files have CRLF line ends


def test_ply_round_trip_gives_the_same_sections(view, tmp_path):
    view.to_ply(tmp_path / "v.ply")
    back = read_ply_grid(tmp_path / "v.ply")
    assert back.units == "mm" and back.pose == view.pose and back.device.type == "grid"
    # the same jump rule for both (a measured grid's default is stricter than a sensor model's)
    a, b = cv.extract_sections(view, PLANES, max_incidence=80), cv.extract_sections(back, PLANES, max_incidence=80)
    assert [len(x) for x in a] == [len(x) for x in b] and len(a.curves) > 5
    for ca, cb in zip(a.curves, b.curves):
        assert np.allclose(ca.points, cb.points, atol=1e-3)  # float32 vertices in the file


def test_a_sample_the_scanner_gave_no_confidence_is_no_return(view, tmp_path):
    pts = view.points("device")
    valid = view.valid.reshape(-1)
    xyz = pts.reshape(-1, 3)[valid]
    conf = np.where(np.arange(len(xyz)) % 7 == 0, 0.0, 0.8)  # every 7th sample untrusted
    index = np.cumsum(valid) - 1
    lines = ["ply", "format ascii 1.0", f"obj_info num_cols {view.shape[1]}", f"obj_info num_rows {view.shape[0]}",
             f"element vertex {len(xyz)}", "property float x", "property float y", "property float z",
             "property float confidence", f"element range_grid {valid.size}",
             "property list uchar int vertex_indices", "end_header"]
    lines += [f"{x:.7g} {y:.7g} {z:.7g} {c:g}" for (x, y, z), c in zip(xyz, conf)]
    lines += [f"1 {i}" if v else "0" for v, i in zip(valid, index)]
    (tmp_path / "c.ply").write_text("\n".join(lines) + "\n")
    got = read_ply_grid(tmp_path / "c.ply", units="mm").ranges.reshape(-1)
    untrusted = np.zeros(valid.size, bool)
    untrusted[np.flatnonzero(valid)[conf == 0]] = True
    assert np.isnan(got[untrusted]).all() and untrusted.sum() > 10
    kept = valid & ~untrusted
    assert np.allclose(got[kept], view.ranges.reshape(-1)[kept], rtol=1e-6)


def test_ascii_and_binary_agree(view, tmp_path):
    view.to_ply(tmp_path / "b.ply")
    ascii_ply(view, tmp_path / "a.ply")
    a = read_ply_grid(tmp_path / "a.ply", units="mm", pose=view.pose)
    b = read_ply_grid(tmp_path / "b.ply")
    assert np.array_equal(np.isnan(a.ranges), np.isnan(b.ranges))
    assert np.allclose(a.ranges, b.ranges, equal_nan=True, rtol=1e-6)


@needs_bunny
def test_bunny_model_against_the_reference_slices():
    """The README's bunny model (ten scans, y = 0.040 .. 0.180 m every 1 mm) against the
    reference mesh's exact slices: median <= 0.06 mm, p90 <= 0.2 mm, coverage >= 99% within
    1 mm, and every closed loop of the reference matched by a closed loop of the model."""
    # Credit: Stanford Computer Graphics Laboratory (Stanford 3D Scanning Repository).
    import shapely
    import trimesh

    ref = trimesh.load(BUNNY / "reconstruction" / "bun_zipper.ply", process=False)
    planes = cv.parse_planes("y:0.040:0.180:0.001")
    model = cv.CrossSectionModel(planes)
    for v in read_conf(BUNNY / "bun.conf"):
        model.update(v)
    d_all, covered, total, ref_closed, matched, both_closed = [], 0.0, 0.0, 0, 0, 0
    for k, pl in enumerate(planes):
        sec = ref.section(plane_origin=pl.origin, plane_normal=pl.normal)
        loops = [pl.to_2d(sec.vertices[e.points]) for e in sec.entities]
        ml = shapely.MultiLineString(loops)
        curves = [np.vstack([c.points2d, c.points2d[:1]]) if c.closed else c.points2d for c in model[k]]
        for c in curves:
            d_all.append(shapely.distance(shapely.points(c), ml))
        samples = shapely.line_interpolate_point(ml, np.arange(0, ml.length, 2e-4))
        near = shapely.distance(samples, shapely.MultiLineString(curves)) < 1e-3 if curves else 0.0
        covered += np.mean(near) * ml.length
        total += ml.length
        if all(e.closed for e in sec.entities):
            ref_closed += 1
            both_closed += model.plane_closed(k)
            closed = [shapely.LineString(c) for c, m in zip(curves, model[k]) if m.closed]
            # each reference loop lies along one closed model loop (95% of it within 1 mm: closures
            # bridge stretches of a few mm that no scan saw, and the coverage above counts those)
            ok = all(any(np.mean(shapely.distance(shapely.points(np.asarray(q)[::3]), c) < 1e-3) >= 0.95
                         for c in closed) for q in loops)
            matched += ok
    d = np.concatenate(d_all) * 1000  # mm
    assert np.median(d) <= 0.06
    assert np.percentile(d, 90) <= 0.2
    assert covered / total >= 0.99
    assert model.closed_planes >= 136  # most of the body closes (parts of the ears and head are unseen)
    assert ref_closed >= 30 and matched == ref_closed  # every loop the reference closes is closed
    # y = 0.074 cuts the tip of the tail: the scans see a small island there that the reference
    # (0.6-1 mm lower) lacks, only partly; it stays open, every other such plane is closed
    assert both_closed >= ref_closed - 1


def _cyberware_scan(apex_yz, rows=300, cols=200):
    """Points of a sphere scanned like a Cyberware head: rows fan from ``apex_yz`` in y-z, the
    head steps 0.5 mm along x per column (metres, NaN = no hit)."""
    phi = np.radians(np.linspace(-7.0, 0.0, rows))
    d = np.stack([np.sin(phi), -np.cos(phi)], axis=1)  # each row's beam in y-z
    x = -0.05 + 0.0005 * np.arange(cols)
    c, radius = np.array([0.0, 0.10, -0.55]), 0.06
    o = np.zeros((rows, cols, 3))
    o[..., 0] = x[None, :]
    o[..., 1:] = apex_yz
    dirs = np.zeros((rows, cols, 3))
    dirs[..., 1:] = d[:, None, :]
    oc = o - c
    b = np.einsum("ijk,ijk->ij", oc, dirs)
    disc = b * b - (np.einsum("ijk,ijk->ij", oc, oc) - radius * radius)
    t = -b - np.sqrt(np.where(disc > 0, disc, np.nan))
    return o + t[..., None] * dirs


def test_cyberware_viewpoint_is_the_apex_of_the_rows():
    apex = np.array([0.17, 0.80])
    pts = _cyberware_scan(apex)
    got = cyberware_viewpoint(pts)
    x = pts[..., 0][np.isfinite(pts[..., 0])]
    assert abs(got[0] - 0.5 * (x.min() + x.max())) < 1e-9
    assert np.allclose(got[1:], apex, atol=1e-3)  # metres: the fan's apex, recovered from the points
    # a rigid shift of the scan shifts the estimate with it
    moved = pts + np.array([0.01, -0.02, 0.03])
    assert np.allclose(cyberware_viewpoint(moved), got + np.array([0.01, -0.02, 0.03]), atol=1e-6)
    # too few rows to fit: 2.5 scan sizes above the highest point
    hit = np.flatnonzero(np.isfinite(pts[..., 2]).sum(axis=1) >= 20)
    flat = np.full_like(pts, np.nan)
    flat[hit[:5]] = pts[hit[:5]]
    fb = cyberware_viewpoint(flat)
    q = flat[np.isfinite(flat).all(axis=-1)]
    assert np.isclose(fb[2], q[:, 2].max() + 2.5 * np.linalg.norm(q.max(axis=0) - q.min(axis=0)))
    # the estimate does not depend on the unit: the same scan in millimetres
    assert np.allclose(cyberware_viewpoint(pts * 1000.0), got * 1000.0, rtol=1e-9, atol=1e-6)


@needs_bunny
def test_stanford_conf_pose_convention_against_the_reference_mesh():
    # Credit: Stanford Computer Graphics Laboratory (Stanford 3D Scanning Repository).
    import trimesh

    ref = trimesh.load(BUNNY / "reconstruction" / "bun_zipper.ply", process=False)
    tree = cKDTree(ref.vertices)
    views = read_conf(BUNNY / "bun.conf")
    assert [v.name for v in views][:3] == ["bun000", "bun045", "bun090"] and len(views) == 10
    for v in views:
        assert v.units == "m" and v.shape == (400, 512)
        d = tree.query(v.points("model")[v.valid])[0]
        assert np.median(d) < 0.001  # within 1 mm of the reference (its vertices are ~1 mm apart)
    # the other reading of the quaternion puts bun045 centimetres off: the test can tell them apart
    line = next(l for l in (BUNNY / "bun.conf").read_text().splitlines() if "bun045" in l).split()
    t, q = np.array(line[2:5], float), np.array(line[5:9], float)
    wrong = cv.Pose(Rotation.from_quat(q).as_matrix(), t)
    v = views[1]
    d = tree.query(wrong.apply(v.points("device")[v.valid]))[0]
    assert np.median(d) > 0.01


def test_an_ascii_grid_read_by_the_fast_path_or_token_by_token_is_the_same(view, tmp_path, monkeypatch):
    # (the usual layout's integers go through numpy's C parser; any other layout, and any file
    # the fast path cannot read, token by token, which names what is wrong)
    import crossview.rangeimage.readers.ply as ply

    ascii_ply(view, tmp_path / "a.ply")
    taken = []
    fast = ply._parse_ascii_grid
    monkeypatch.setattr(ply, "_parse_ascii_grid", lambda *a: taken.append(fast(*a)) or taken[-1])
    a = read_ply_grid(tmp_path / "a.ply", units="mm")
    assert taken[-1] is not None
    monkeypatch.setattr(ply, "_parse_ascii_grid", lambda *a: None)
    b = read_ply_grid(tmp_path / "a.ply", units="mm")
    assert np.array_equal(a.ranges, b.ranges, equal_nan=True)
    assert np.array_equal(a.device.directions(), b.device.directions(), equal_nan=True)
    monkeypatch.setattr(ply, "_parse_ascii_grid", lambda *a: taken.append(fast(*a)) or taken[-1])
    raw = (tmp_path / "a.ply").read_bytes()
    head, body = raw.split(b"end_header\r\n")
    # two vertices on one line: read token by token, to the same image
    first, second, rest = body.split(b"\r\n", 2)
    (tmp_path / "joined.ply").write_bytes(head + b"end_header\r\n" + first + b" " + second + b"\r\n" + rest)
    c = read_ply_grid(tmp_path / "joined.ply", units="mm")
    assert taken[-1] is None and np.array_equal(c.ranges, b.ranges, equal_nan=True)
    # an element after the grid: read token by token, to the same image
    (tmp_path / "after.ply").write_bytes(head + b"element note 1\r\nproperty float a\r\nend_header\r\n" + body
                                         + b"7\r\n")
    d = read_ply_grid(tmp_path / "after.ply", units="mm")
    assert taken[-1] is None and np.array_equal(d.ranges, b.ranges, equal_nan=True)
    # a vertex coordinate that is no number: named, on the fast path as token by token
    bad = raw.replace(b"end_header\r\n", b"end_header\r\nnope", 1).replace(first + b"\r\n", b" 0 0\r\n", 1)
    (tmp_path / "nan.ply").write_bytes(bad)
    with pytest.raises(cv.FileFormatError, match="nan.ply: element 'vertex' holds 'nope' where a number belongs"):
        read_ply_grid(tmp_path / "nan.ply")
    # a list length that is no integer: the same error as token by token
    (tmp_path / "float.ply").write_bytes(raw.replace(b"\r\n0\r\n", b"\r\n0.0\r\n", 1))
    with pytest.raises(cv.FileFormatError, match="float.ply: truncated or malformed in element 'range_grid'"):
        read_ply_grid(tmp_path / "float.ply")
    assert taken[-1] is None
    # an index too large for 64 bits: an error naming the file and the index, not a traceback
    (tmp_path / "huge.ply").write_bytes(raw.replace(b"\r\n1 0\r\n", b"\r\n1 99999999999999999999\r\n", 1))
    with pytest.raises(cv.FileFormatError, match="huge.ply: element 'range_grid' holds index 99999999999999999999"):
        read_ply_grid(tmp_path / "huge.ply")
    assert taken[-1] is None


def test_damaged_ply_files(view, tmp_path):
    view.to_ply(tmp_path / "v.ply")
    raw = (tmp_path / "v.ply").read_bytes()
    (tmp_path / "trunc.ply").write_bytes(raw[: len(raw) - 500])
    with pytest.raises(cv.FileFormatError, match="trunc.ply: truncated"):
        read_ply_grid(tmp_path / "trunc.ply")
    (tmp_path / "type.ply").write_bytes(raw.replace(b"property float z", b"property quad z", 1))
    with pytest.raises(cv.FileFormatError, match="unknown PLY property type 'quad'"):
        read_ply_grid(tmp_path / "type.ply")
    (tmp_path / "nogrid.ply").write_bytes(raw.replace(b"obj_info num_cols", b"obj_info nm_cols", 1))
    with pytest.raises(cv.FileFormatError, match="num_cols"):
        read_ply_grid(tmp_path / "nogrid.ply")
    ascii_ply(view, tmp_path / "a.ply")
    data = (tmp_path / "a.ply").read_bytes().replace(b"\r\n1 0\r\n", b"\r\n1 999999\r\n", 1)
    (tmp_path / "range.ply").write_bytes(data)
    with pytest.raises(cv.FileFormatError, match="range_grid index 999999 out of range"):
        read_ply_grid(tmp_path / "range.ply")
    (tmp_path / "x.conf").write_text("bmesh a.ply 0 0 0 0 0 0\n")
    with pytest.raises(cv.FileFormatError, match="x.conf: line 1"):
        read_conf(tmp_path / "x.conf")


def test_import_command(view, tmp_path, capsys):
    view.to_ply(tmp_path / "v.ply")
    assert main(["import", str(tmp_path / "v.ply"), "-o", str(tmp_path / "out")]) == 0
    back = cv.load_view(tmp_path / "out" / "v.npz")
    assert back.device.type == "grid" and back.pose == view.pose
    assert main(["import", str(tmp_path / "v.xyz"), "-o", str(tmp_path / "out")]) == 2
    assert "unsupported file type '.xyz'" in capsys.readouterr().err


E57 = BUNNY.parent / "e57"
needs_e57 = pytest.mark.skipif(not (E57 / "pumpARowColumnIndexNoInvalidPoints.e57").is_file(),
                               reason=f"E57 test scans not found at {E57} (../shared/data)")


@needs_e57
def test_pump_scan_sections_never_bridge_no_return_cells():
    # libE57 test data, (c) 2008 Carnahan-Proctor and Cross, Inc. (libE57 Test Data License).
    from crossview.rangeimage.readers import read_e57

    (view,) = read_e57(E57 / "pumpARowColumnIndexNoInvalidPoints.e57")
    assert view.shape == (1074, 345) and view.units == "m"
    assert view.valid.sum() == 155201 and 0.40 < view.valid.mean() < 0.43  # 41.9% of cells hold a point
    planes = cv.ParallelPlanes([0, 0, 1], [-1.0, -0.5, 0.0, 0.5, 1.0])
    sections = cv.extract_sections(view, planes)
    assert sum(len(c) for c in sections.curves) > 200
    ok = view.valid
    for c in sections.curves:
        mid = 0.5 * (c.pixels[1:] + c.pixels[:-1])
        i, j = np.floor(mid[:, 0]).astype(int), np.floor(mid[:, 1]).astype(int)
        i, j = np.clip(i, 0, ok.shape[0] - 2), np.clip(j, 0, ok.shape[1] - 2)
        corners = ok[i, j].astype(int) + ok[i + 1, j] + ok[i, j + 1] + ok[i + 1, j + 1]
        assert np.all(corners >= 3)  # every step of every curve lies in a cell with data
        assert np.all(np.abs(np.diff(c.pixels, axis=0)).max(axis=1) <= 1.0 + 1e-9)


@needs_e57
def test_e57_without_a_grid_is_refused():
    from crossview.rangeimage.readers import read_e57

    with pytest.raises(cv.FileFormatError, match="tiny_spherical.e57: scan 0 has no rowIndex/columnIndex grid"):
        read_e57(E57 / "tiny_spherical.e57")


def test_e57_round_trip_gives_the_same_sections(view, tmp_path):
    from crossview.rangeimage.readers import read_e57, write_e57

    write_e57([view], tmp_path / "v.e57")
    (back,) = read_e57(tmp_path / "v.e57")
    assert back.shape == view.shape and np.allclose(back.pose.matrix, view.pose.matrix)
    a, b = cv.extract_sections(view, PLANES, max_incidence=80), cv.extract_sections(back, PLANES, max_incidence=80)
    assert [len(x) for x in a] == [len(x) for x in b] and len(a.curves) > 5
    for ca, cb in zip(a.curves, b.curves):
        assert np.allclose(ca.points, cb.points, atol=1e-6)
    (tmp_path / "junk.e57").write_bytes(b"not an e57 file at all" * 50)
    with pytest.raises(cv.FileFormatError, match="junk.e57: not a readable E57 file"):
        read_e57(tmp_path / "junk.e57")


def test_e57_with_several_scans_keeps_each_pose(view, tmp_path):
    """Two scans in one file, each with its own pose, read back as two views in order."""
    from crossview.rangeimage.readers import read_e57, write_e57

    turned = cv.Pose(Rotation.from_euler("z", 30, degrees=True).as_matrix(), [5.0, -2.0, 1.0]).compose(view.pose)
    second = cv.RangeImage(view.ranges, view.device, turned, units=view.units, name="second")
    write_e57([view, second], tmp_path / "two.e57")
    a, b = read_e57(tmp_path / "two.e57")
    assert b.name == "second" and np.allclose(a.pose.matrix, view.pose.matrix)
    assert np.allclose(b.pose.matrix, turned.matrix)
    ok = view.valid
    # a measured grid keeps its beam directions to float32 precision (6e-8 rad): points within
    # a ten-millionth of their range
    tol = 1e-7 * float(np.nanmax(view.ranges))
    assert np.allclose(b.points("model")[ok], second.points("model")[ok], rtol=0, atol=tol)


def _no_name(header, key):
    raise KeyError(key)  # an unnamed scan


class _FakeE57:
    """What read_e57 asks of pye57, for a scan with spherical coordinates (pye57 writes
    Cartesian only)."""

    def __init__(self, data, rotation, translation):
        self.scan_count, self._data = 1, data
        self._header = type("Header", (), {"point_fields": list(data), "rotation": rotation,
                                            "translation": translation, "__getitem__": _no_name})()

    def get_header(self, i):
        return self._header

    def read_scan_raw(self, i):
        return self._data


def test_e57_spherical_coordinates_and_invalid_points(tmp_path, monkeypatch):
    """sphericalRange/Azimuth/Elevation on a row/column grid: E57's convention (azimuth from +x
    towards +y, elevation from the x-y plane), points flagged invalid are no return, the pose
    maps the scan's frame to the file's."""
    import pye57

    from crossview.rangeimage.readers import read_e57

    rows, cols = np.meshgrid(np.arange(4), np.arange(5), indexing="ij")
    az, el = np.radians(10.0 * cols - 20.0), np.radians(5.0 * rows)
    r = 2.0 + 0.1 * rows + 0.01 * cols
    invalid = ((rows + cols) % 3 == 0).astype(np.int8)
    data = {"sphericalRange": r.ravel(), "sphericalAzimuth": az.ravel(), "sphericalElevation": el.ravel(),
            "sphericalInvalidState": invalid.ravel(), "rowIndex": rows.ravel(), "columnIndex": cols.ravel()}
    q = Rotation.from_euler("z", 90, degrees=True).as_quat(scalar_first=True)
    monkeypatch.setattr(pye57, "E57", lambda path: _FakeE57(data, q, np.array([1.0, 2.0, 3.0])))
    (tmp_path / "s.e57").write_bytes(b"stub")
    (v,) = read_e57(tmp_path / "s.e57")
    assert v.shape == (4, 5) and v.name == "s-0" and v.units == "m"
    assert np.array_equal(v.valid, invalid == 0)
    local = np.stack([r * np.cos(el) * np.cos(az), r * np.cos(el) * np.sin(az), r * np.sin(el)], axis=-1)
    expect = local @ Rotation.from_quat(q, scalar_first=True).as_matrix().T + [1.0, 2.0, 3.0]
    assert np.allclose(v.points("model")[v.valid], expect[v.valid], atol=1e-9)


def test_depth_png_and_tiff_with_camera_file(tmp_path, capsys):
    import json

    import tifffile
    from PIL import Image

    from crossview.rangeimage.readers import read_depth

    ball = cv.sphere([0, 0, 0], 40)
    R = cv.look_at_rotation([0.0, -300.0, 60.0], [0, 0, 0], [0, 0, 1])
    cam = cv.Sensor("cam", cv.PinholeDevice.from_fov(120, 160, 30.0), cv.Pose(R, [0.0, -300.0, 60.0]))
    view = cv.Scene([("ball", ball)], [cam]).scan()[0]
    d = cam.device
    camera = {"fx": d.fx, "fy": d.fy, "cx": d.cx, "cy": d.cy, "depth_scale": 0.01, "units": "mm",
              "pose": view.pose.to_dict()}
    counts = np.nan_to_num(np.round(view.depth() / 0.01), nan=0).astype(np.uint16)
    Image.fromarray(counts).save(tmp_path / "frame.png")
    (tmp_path / "frame.json").write_text(json.dumps(camera))
    png = read_depth(tmp_path / "frame.png")
    assert png.device.type == "pinhole" and png.pose == view.pose
    assert np.array_equal(png.valid, view.valid)
    assert np.nanmax(np.abs(png.ranges - view.ranges)) < 0.01  # quantised to 0.01 mm of depth
    tifffile.imwrite(tmp_path / "frame.tif", view.depth())
    tif = read_depth(tmp_path / "frame.tif", {**camera, "depth_scale": 1.0})
    assert np.allclose(tif.ranges, view.ranges, equal_nan=True, rtol=1e-6)
    planes = cv.ParallelPlanes.from_range([0, 0, 1], -30.0, 30.0, 10.0)
    a, b = cv.extract_sections(view, planes), cv.extract_sections(tif, planes)
    assert [len(x) for x in a] == [len(x) for x in b]
    with pytest.raises(cv.InputError, match="camera.fx: missing"):
        read_depth(tmp_path / "frame.tif", {"fy": 1, "cx": 1, "cy": 1})
    Image.fromarray(np.zeros((4, 4, 3), np.uint8)).save(tmp_path / "rgb.png")
    with pytest.raises(cv.FileFormatError, match="rgb.png: expected a 16-bit or float depth image"):
        read_depth(tmp_path / "rgb.png", camera)
    assert main(["import", str(tmp_path / "frame.png"), "-o", str(tmp_path / "out")]) == 0
    assert cv.load_view(tmp_path / "out" / "frame.npz").device.type == "pinhole"


def test_a_depth_step_in_a_cyberware_grid_is_never_bridged():
    """A Cyberware-like scan (rows fan from an apex in y-z, the head steps 0.5 mm along x) of
    two flat faces 4 mm apart in depth: with the viewpoint estimated from the scan, as the
    reader does, no contour crosses the step (it ends there with reason "jump"). A step of
    eight sample spacings is steeper than a measured grid's 75 degrees but within 85: the
    sensor models' 85 degrees stop it only as a lone leap (docs/sections.md)."""
    rows, cols = 300, 200
    apex = np.array([0.17, 0.80])
    phi = np.radians(np.linspace(-9.0, 0.0, rows))
    d = np.stack([np.sin(phi), -np.cos(phi)], axis=1)
    x = -0.05 + 0.0005 * np.arange(cols)
    z_face = np.where(x < 0, -0.500, -0.504)
    t = (z_face[None, :] - apex[1]) / d[:, None, 1]
    pts = np.zeros((rows, cols, 3))
    pts[..., 0] = x[None, :]
    pts[..., 1] = apex[0] + t * d[:, None, 0]
    pts[..., 2] = apex[1] + t * d[:, None, 1]
    view = cv.RangeImage.from_points(pts, cv.Pose.identity(), units="m", viewpoint=cyberware_viewpoint(pts))
    planes = cv.ParallelPlanes.from_range([0, 1, 0], 0.05, 0.15, 0.01)

    def bridging(sections):
        return sum(bool(np.any((c.points[:, 2] < -0.5005) & (c.points[:, 2] > -0.5035)))
                   for k in range(len(planes)) for c in sections[k])

    s = cv.extract_sections(view, planes)
    assert bridging(s) == 0
    ends = [r for k in range(len(planes)) for c in s[k] for r in c.end_reasons]
    assert ends.count("jump") >= len(planes)  # each plane's contour stops at the step
    # within 85 degrees the step is no jump by its length, only by its short neighbours
    steep = cv.extract_sections(view, planes, max_incidence=85.0)
    assert bridging(steep) == 0
    assert [r for k in range(len(planes)) for c in steep[k] for r in c.end_reasons].count("jump") >= len(planes)
