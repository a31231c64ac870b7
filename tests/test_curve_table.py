"""The curve table: the one value from the tracing kernels to the database."""

import numpy as np
import pytest
import shapely

import crossview as cv
from crossview.sections import CurveTable, EndReason

PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 2.0, 58.0, 4.0)


@pytest.fixture(scope="module")
def sections(seed_scene):
    return cv.extract_sections(seed_scene.scan_sensor(seed_scene.sensors[0]), PLANES)


def test_sections_are_views_of_their_table(sections):
    t = sections.table
    assert len(t) == len(sections.curves) > 10 and t.num_points == sections.num_points
    plane_by_plane = np.concatenate([t.of_plane(k) for k in range(len(PLANES))])
    assert sorted(plane_by_plane.tolist()) == list(range(len(t)))
    for c, curve in zip(plane_by_plane, sections.curves):
        a, b = t.offsets[c], t.offsets[c + 1]
        assert np.shares_memory(curve.points2d, t.points2d) or len(curve) == 0
        assert np.array_equal(curve.points, t.points[a:b]) and curve.plane == t.plane[c]
        assert curve.end_reasons == t.end_labels(c) and curve.closed == t.closed[c]
        assert np.array_equal(curve.pixels, t.columns["pixels"][a:b])
    with pytest.raises(ValueError):
        t.points2d[0, 0] = 1.0  # a value


def test_the_table_round_trips_through_its_file_and_lists(sections, tmp_path):
    t = sections.table
    t.save(tmp_path / "t.npz")
    back = CurveTable.load(tmp_path / "t.npz")
    for k, v in t.to_arrays().items():
        assert np.array_equal(back.to_arrays()[k], v), k
    again = cv.Sections(PLANES, [list(sections[k]) for k in range(len(PLANES))])  # (plane by plane)
    order = np.concatenate([t.of_plane(k) for k in range(len(PLANES))])
    assert all(np.array_equal(a, b) for a, b in zip(again.table.to_arrays().values(), t.take(order).to_arrays().values()))
    (tmp_path / "bad.npz").write_bytes(b"not an archive")
    with pytest.raises(cv.FileFormatError, match="bad.npz: not a readable curve table"):
        CurveTable.load(tmp_path / "bad.npz")


@pytest.fixture(scope="module")
def open_and_closed(seed_scene, sections):
    """One view's open curves and the three views' closed contours in one table."""
    model = cv.CrossSectionModel(PLANES)
    for s in seed_scene.sensors:
        model.update(seed_scene.scan_sensor(s))
    bare = [CurveTable(t.offsets, t.plane, t.closed, t.ends, t.points2d) for t in (sections.table, model.table())]
    return CurveTable.concat(bare)


def test_the_table_is_shapelys_ragged_array(open_and_closed):
    t = open_and_closed
    assert t.closed.any() and (~t.closed).any()  # both kinds are checked
    geoms = t.to_shapely()
    assert len(geoms) == len(t)
    for c, g in enumerate(geoms):
        q = t.points2d[t.offsets[c]:t.offsets[c + 1]]
        assert isinstance(g, shapely.LinearRing if t.closed[c] else shapely.LineString)
        coords = shapely.get_coordinates(g)
        assert np.array_equal(coords[: len(q)], q) and len(coords) == len(q) + bool(t.closed[c])
    opened = t.take(np.flatnonzero(~t.closed))  # open curves: the table's arrays are the ragged array
    kind, coords, (offsets,) = shapely.to_ragged_array(opened.to_shapely())
    assert kind == shapely.GeometryType.LINESTRING
    assert np.array_equal(coords, opened.points2d) and np.array_equal(offsets, opened.offsets)
    k = int(t.plane[np.flatnonzero(t.closed)[0]])
    assert all(isinstance(g, shapely.LinearRing) == bool(cl) for g, cl in zip(t.to_shapely(k), t.closed[t.of_plane(k)]))
    back = CurveTable.from_shapely(geoms, t.plane)
    for key in ("offsets", "plane", "closed", "points2d"):
        assert np.array_equal(getattr(back, key), getattr(t, key)), key
    assert np.all(back.ends[t.closed] == EndReason.NONE) and np.all(back.ends[~t.closed] == EndReason.MISSING)
    with pytest.raises(cv.InputError, match="geometry 1 is a .*Polygon.* LinearRing"):
        CurveTable.from_shapely([geoms[0], shapely.box(0, 0, 1, 1)], 0)
    both = t.take(np.array([0, len(t) - 1]))
    assert len(both) == 2 and both.num_points == int(t.sizes[0] + t.sizes[-1])
    assert np.array_equal(both.points2d[-t.sizes[-1]:], t.points2d[-t.sizes[-1]:])
    cat = CurveTable.concat([both, both])
    assert len(cat) == 4 and np.array_equal(cat.points2d[: both.num_points], both.points2d)


def test_bad_tables_are_refused():
    ok = dict(offsets=[0, 2], plane=[0], closed=[False], ends=[[1, 2]], points2d=[[0, 0], [1, 0]])
    CurveTable(**ok)
    for key, value, words in (("offsets", [0, 3], "offsets end at 3"), ("offsets", [1, 2], "start at 0"),
                              ("ends", [[1, 9]], "EndReason"), ("plane", [0, 1], "1/1")):
        with pytest.raises(cv.InputError, match=words):
            CurveTable(**{**ok, key: value})
    assert CurveTable(**ok).end_labels(0) == ("missing", "jump")
    assert [r.label for r in EndReason] == ["", "missing", "jump", "border", "bound"]
    assert [EndReason.label_of(int(r)) for r in EndReason] == [r.label for r in EndReason]  # codes 0, 1, ...


def test_the_model_state_is_its_table(seed_scene):
    model = cv.CrossSectionModel(PLANES)
    model.update(seed_scene.scan_sensor(seed_scene.sensors[0]))
    t, st = model.table(), model.state()
    assert np.array_equal(st["pts"], t.points2d) and np.array_equal(st["w"], t.columns["weight"])
    assert len(t) == sum(len(model[k]) for k in range(len(model)))
    back = cv.CrossSectionModel.from_state(PLANES, st)
    assert all(np.array_equal(a, b) for a, b in zip(back.table().to_arrays().values(), t.to_arrays().values()))
