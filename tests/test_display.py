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
