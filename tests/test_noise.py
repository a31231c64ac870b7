"""The noise model: measured statistics against the set values."""

import numpy as np
import pytest

import crossview as cv
from conftest import spherical_sensor

WALL = cv.box([0, 0, 0], [2000, 2000, 10])  # top face z = 5, seen from above


def wall_view(noise, rows=400, cols=400, fov=20.0):
    sensor = spherical_sensor([0.0, 0.0, 505.0], [0, 0, 0], rows=rows, cols=cols, alpha=(-fov, fov),
                              beta=(-fov, fov), up=(0, 1, 0), noise=noise)
    scene = cv.Scene([("wall", WALL)], [sensor])
    clean = scene.rbuffer.cast(sensor.device, sensor.pose)
    return scene.scan()[0], clean


def test_constant_sigma_is_measured_within_5_percent():
    view, clean = wall_view(cv.NoiseModel(sigma=0.1, seed=3))
    err = (view.ranges.astype(float) - clean.ranges)[np.isfinite(clean.ranges)]
    assert err.size == 160000
    assert abs(err.std() / 0.1 - 1) < 0.05
    assert abs(err.mean()) < 0.01


def test_proportional_and_incidence_terms():
    view, clean = wall_view(cv.NoiseModel(sigma_proportional=2e-4, seed=1))
    r = clean.ranges
    err = view.ranges - r
    z = err / (2e-4 * r)
    assert abs(z.std() - 1) < 0.05
    view, clean = wall_view(cv.NoiseModel(sigma_incidence=0.5, seed=2))
    theta = clean.incidence.astype(float)
    keep = theta > np.radians(10)
    z = (view.ranges - clean.ranges)[keep] / (0.5 * np.tan(theta[keep]))
    assert keep.sum() > 10000
    assert abs(z.std() - 1) < 0.05


def test_dropout_quantization_and_seed():
    view, clean = wall_view(cv.NoiseModel(dropout=0.2, quantization=0.5, seed=7))
    lost = np.isnan(view.ranges).mean()
    assert abs(lost - 0.2) < 0.01
    kept = view.ranges[np.isfinite(view.ranges)]
    assert np.allclose(kept / 0.5, np.round(kept / 0.5), atol=1e-3)
    again, _ = wall_view(cv.NoiseModel(dropout=0.2, quantization=0.5, seed=7))
    other, _ = wall_view(cv.NoiseModel(dropout=0.2, quantization=0.5, seed=8))
    assert again.ranges.tobytes() == view.ranges.tobytes()
    assert other.ranges.tobytes() != view.ranges.tobytes()


def test_mixed_pixels_lie_between_foreground_and_background():
    step = cv.box([0, 0, 0], [2000, 2000, 10]) | cv.box([0, 0, 30], [100, 2000, 50])
    sensor = spherical_sensor([0.0, 0.0, 505.0], [0, 0, 0], rows=200, cols=200, up=(0, 1, 0),
                              noise=cv.NoiseModel(mixed_pixels=1.0, mixed_threshold=5.0, seed=4))
    scene = cv.Scene([("step", step)], [sensor])
    clean = scene.rbuffer.cast(sensor.device, sensor.pose).ranges
    noisy = scene.scan()[0].ranges
    changed = noisy != clean
    assert changed.sum() > 100
    # Only pixels next to a depth jump change, and they move away from the sensor, never past the far side.
    assert np.all(noisy[changed] > clean[changed])
    assert np.nanmax(noisy) <= np.nanmax(clean) + 1e-3


def test_bad_noise_values_are_rejected():
    with pytest.raises(cv.InputError, match="noise.sigma"):
        cv.NoiseModel(sigma=-1)
    with pytest.raises(cv.InputError, match="noise.dropout"):
        cv.NoiseModel(dropout=1.0)
    with pytest.raises(cv.InputError, match="noise.seed"):
        cv.NoiseModel(seed=1.5)
    with pytest.raises(cv.InputError, match="noise.bogus"):
        cv.NoiseModel.from_dict({"bogus": 1})
