import os

import numpy as np
import pytest

import crossview as cv

# The CLI's first-run warm-up (cli/_warmup.py) would add its two lines to whichever command a
# test runs first on a cold cache; tests/test_first_run.py tests it on its own.
os.environ["CROSSVIEW_WARMUP"] = "0"


def spherical_sensor(position, look_at, rows=96, cols=96, alpha=(-10.0, 10.0), beta=(-10.0, 10.0), up=(0, 0, 1),
                     noise=None, max_range=np.inf, name="s"):
    R = cv.look_at_rotation(position, look_at, up)
    return cv.Sensor(name, cv.SphericalDevice(rows, cols, alpha, beta), cv.Pose(R, position),
                     max_range=max_range, noise=noise)


def ray_sphere(origin, dirs, center, radius):
    """Nearest positive range of each beam to an ideal sphere (NaN = miss)."""
    oc = np.asarray(center, float) - np.asarray(origin, float)
    b = dirs @ oc
    disc = b * b - (oc @ oc - radius * radius)
    with np.errstate(invalid="ignore"):
        r = b - np.sqrt(disc)
    return np.where(disc >= 0, r, np.nan)


@pytest.fixture(scope="session")
def seed_scene():
    from pathlib import Path

    return cv.load_scene(Path(__file__).parent.parent / "examples" / "seed.toml")
