"""Displays: intensity mapping and the floating-horizon hidden-line rule."""

import numpy as np
import pytest

import crossview as cv
from crossview.display import NO_RETURN_COLOUR


def test_intensity_near_is_bright_and_no_return_is_marked():
    r = np.array([[100.0, 200.0], [150.0, np.nan]])
    img = cv.intensity_image(r)
    assert img.shape == (2, 2, 3) and img.dtype == np.uint8
    assert img[0, 0, 0] == 255 and img[0, 1, 0] == 40 and 40 < img[1, 0, 0] < 255
    assert tuple(img[1, 1]) == NO_RETURN_COLOUR
    eq = cv.intensity_image(r, equalize=True)
    assert eq[0, 0, 0] > eq[1, 0, 0] > eq[0, 1, 0]
    assert tuple(eq[1, 1]) == NO_RETURN_COLOUR


def test_equalize_spreads_a_narrow_range():
    rng = np.random.default_rng(0)
    r = 300 + rng.random((64, 64)) ** 8 * 10  # most values bunched near 300
    plain = cv.intensity_image(r)[..., 0].astype(float)
    eq = cv.intensity_image(r, equalize=True)[..., 0].astype(float)
    assert eq.std() > 1.5 * plain.std()


def test_floating_horizon_hides_profiles_behind_a_ridge():
    H, W = 64, 64
    r = np.full((H, W), 500.0)
    r[40:44, :] = 100.0  # a tall, near ridge across the image, in front of rows 0..39
    pic = cv.floating_horizon(r, step=1, height=0.5, shear=0.0, size=(200, W))
    flat_only = cv.floating_horizon(np.full((H, W), 500.0), step=1, height=0.5, shear=0.0, size=(200, W))
    assert pic.dtype == np.uint8 and set(np.unique(pic)) <= {0, 255}
    # Without the ridge the back rows draw lines high up the picture; the ridge hides
    # those that lie below its top, so fewer pixels are inked above the ridge's base.
    ridge_top = np.argmax((pic == 0).any(axis=1))
    inked_flat = (flat_only[ridge_top + 1:120] == 0).sum()
    inked = (pic[ridge_top + 1:120] == 0).sum()
    assert inked < inked_flat / 2


def test_floating_horizon_draws_every_profile_of_a_plane():
    r = np.full((32, 40), 300.0)
    pic = cv.floating_horizon(r, step=4, shear=0.0, size=(100, 40))
    # A flat field seen from the front: each profile is a horizontal line; 8 profiles.
    rows_inked = np.where((pic == 0).sum(axis=1) > 30)[0]
    groups = np.split(rows_inked, np.where(np.diff(rows_inked) > 1)[0] + 1)
    assert len(groups) == 8


@pytest.mark.parametrize("kw", [{"step": 0}, {"height": 1.5}, {"shear": -0.1}])
def test_floating_horizon_rejects_bad_options(kw):
    with pytest.raises(cv.InputError):
        cv.floating_horizon(np.ones((4, 4)), **kw)


def test_view_axes_put_the_planes_normal_up():
    from crossview.display import view_axes

    for up in ([0, 0, 1], [0, 1, 0], [1, 2, -0.5]):
        u = np.asarray(up, float) / np.linalg.norm(up)
        right, screen_up = view_axes(up, azimuth=37.0, elevation=0.0)
        assert np.isclose(right @ u, 0) and np.allclose(screen_up, u)
        right, screen_up = view_axes(up, azimuth=37.0, elevation=30.0)
        assert np.isclose(np.linalg.norm(right), 1) and np.isclose(right @ screen_up, 0)
        assert np.isclose(screen_up @ u, np.cos(np.radians(30.0)))  # tilted towards the viewer
    # the seed pictures' view is kept: azimuth about z from x
    right, _ = view_axes([0, 0, 1], -60.0, 25.0)
    assert np.allclose(right, [np.cos(np.radians(-60)), np.sin(np.radians(-60)), 0])
    with pytest.raises(cv.InputError, match="up"):
        view_axes([0, 0, 0], 0.0, 0.0)


@pytest.fixture(scope="module")
def partial_model(seed_scene):
    model = cv.CrossSectionModel(cv.parse_planes("z:5:55:10"))
    model.update(seed_scene.scan_sensor(seed_scene.sensors[0]))
    assert model.gaps()
    return model


def test_model_picture_gaps_never_hide_contours(partial_model, monkeypatch):
    with_gaps = cv.display.model_picture(partial_model, annotate=False).astype(int)
    monkeypatch.setattr(type(partial_model), "gaps", lambda self, plane=None: [])
    without = cv.display.model_picture(partial_model, annotate=False).astype(int)
    ink = without.sum(axis=2) < 250  # where the contours draw dark
    assert ink.sum() > 500
    # the gaps pass under them: no contour pixel turns red (drawn over, one would read 190)
    assert (with_gaps[ink][:, 0] - with_gaps[ink][:, 1]).max() < 120
    red = (with_gaps[..., 0] > 150) & (with_gaps[..., 1] < 100)
    assert red.sum() > 50  # and show elsewhere


def test_model_picture_views_differ_and_planes_stay_level(partial_model):
    a = cv.display.model_picture(partial_model, annotate=False)
    b = cv.display.model_picture(partial_model, azimuth=30.0, elevation=10.0, annotate=False)
    assert a.shape == b.shape == (600, 800, 3) and not np.array_equal(a, b)
    # seen edge on (elevation 0), each plane z = const draws as one horizontal band of rows
    side = cv.display.model_picture(partial_model, elevation=0.0, annotate=False)
    rows = np.flatnonzero((side.sum(axis=2) < 600).any(axis=1))
    bands = np.split(rows, np.flatnonzero(np.diff(rows) > 2) + 1)
    assert len(bands) == len(partial_model)
    assert max(len(b) for b in bands) <= 4


def _red(img):
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r > 180) & (g < 90) & (b < 90)


def _blue(img):
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (b > 120) & (r < 110) & (b - r > 60)


def test_plane_picture_shows_the_plane_in_its_frame(seed_scene, partial_model):
    from crossview.display import plane_picture

    k = next(k for k in range(len(partial_model)) if partial_model.gaps(k))
    img = plane_picture(partial_model, k, size=(500, 400))
    assert img.shape == (400, 500, 3)
    assert _red(img).sum() > 100  # the gap and its label
    # a complete model's plane: a closed loop, drawn blue, round (one scale for u and v)
    model = cv.CrossSectionModel(cv.parse_planes("z:45:55:10"))
    for s in seed_scene.sensors:
        model.update(seed_scene.scan_sensor(s))
    disc = plane_picture(model, 0, size=(500, 400))
    ys, xs = np.nonzero(_blue(disc))
    assert len(xs) > 200 and not _red(disc).any()
    assert abs(np.ptp(xs) - np.ptp(ys)) <= 3  # the cone's section is a circle
    with pytest.raises(cv.InputError, match="plane: expected an index in 0..1"):
        plane_picture(model, 2)


def test_intensity_figure_has_a_colour_bar(seed_scene):
    from crossview.display import intensity_figure

    view = seed_scene.scan_sensor(seed_scene.sensors[0])
    fig = intensity_figure(view)
    h, w = view.ranges.shape
    zoom = int(np.ceil(320 / w))
    assert np.array_equal(fig[22:22 + h * zoom, 8:8 + w * zoom], np.repeat(np.repeat(
        cv.intensity_image(view.ranges), zoom, 0), zoom, 1))
    bar = fig[24:22 + min(h * zoom, fig.shape[0] - 62) - 2, 8 + w * zoom + 10 + 7, 0].astype(int)
    assert bar[0] > 240 and bar[-1] < 60 and np.all(np.diff(bar) <= 0)  # near (bright) at the top


def test_model_picture_title():
    model = cv.CrossSectionModel(cv.parse_planes("z:5:55:10"))
    plain = cv.display.model_picture(model, size=(300, 200))
    titled = cv.display.model_picture(model, size=(300, 200), title="seed.db")
    diff = np.abs(plain.astype(int) - titled.astype(int)).sum(axis=2) > 0
    ys, xs = np.nonzero(diff)
    assert len(ys) > 20 and ys.max() < 30 and xs.min() > 150  # top right
