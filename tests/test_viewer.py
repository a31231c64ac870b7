"""The viewer in the browser, driven by headless Chromium (installed by .ci/run where missing)."""

import io
import shutil
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import crossview as cv
from crossview.database import ModelDatabase

CHROMIUM, DRIVER = shutil.which("chromium"), shutil.which("chromedriver")
webdriver = pytest.importorskip("selenium.webdriver")
pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER), reason="chromium and chromedriver not installed")
PLANES = cv.ParallelPlanes.from_range([0, 0, 1], 2.0, 58.0, 4.0)


@pytest.fixture(scope="module")
def seed_views(seed_scene):
    return seed_scene.scan()


@pytest.fixture
def two_views_db(tmp_path, seed_views):
    path = tmp_path / "seed.db"
    with ModelDatabase.create(path, PLANES) as db:
        for v in seed_views[:2]:
            db.add(v)
    return path


def browser(offline=False):
    from selenium.webdriver.chrome.service import Service

    o = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,800", "--use-angle=swiftshader",
              "--enable-unsafe-swiftshader", "--force-device-scale-factor=1"):
        o.add_argument(a)
    if offline:  # every host unreachable: a page that fetched anything would fail
        o.add_argument("--host-resolver-rules=MAP * ~NOTFOUND")
        o.add_argument("--proxy-server=127.0.0.1:9")
    o.binary_location = CHROMIUM
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(DRIVER), options=o)


def wait(d, script, timeout=20.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        value = d.execute_script(script)
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {script}")


def errors(d):
    return [e for e in d.get_log("browser") if e["level"] == "SEVERE"]


def screenshot(d):
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(d.get_screenshot_as_png())).convert("RGB")).astype(int)


@pytest.fixture
def served(two_views_db):
    from crossview.viewer import ViewerServer

    server = ViewerServer(two_views_db, port=0).start()
    d = browser()
    d.get(server.url)
    wait(d, "return document.body.dataset.ready")
    yield server, d, two_views_db
    d.quit()
    server.close()


def test_the_page_draws_the_model_where_its_points_project(served):
    server, d, path = served
    assert errors(d) == []
    img = screenshot(d)
    w = d.execute_script("return document.querySelector('#view canvas').width")
    h = d.execute_script("return document.querySelector('#view canvas').height")
    view = img[:h, :w]
    ink = np.abs(view - 255).sum(axis=2) > 60
    assert ink.mean() > 0.01  # not blank
    with ModelDatabase.open(path, readonly=True) as db:
        model = db.model()
    pts = np.vstack([c.points for k in range(0, len(model), 3) for c in model[k]])[::40]
    xy = np.array(d.execute_script("return window.crossview.project(arguments[0])", pts.tolist()))
    inside = (xy[:, 0] >= 2) & (xy[:, 0] < w - 2) & (xy[:, 1] >= 2) & (xy[:, 1] < h - 2)
    assert inside.mean() > 0.9
    hits = [ink[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3].any() for x, y in xy[inside]]
    assert np.mean(hits) > 0.95  # the contours' pixels are where the model's points project
    # gaps drawn red, the model's numbers in the panel
    red = (view[..., 0] > 180) & (view[..., 1] < 90) & (view[..., 2] < 90)
    assert red.sum() > 50
    assert f"completeness {100 * model.completeness:.2f}%" in d.find_element("id", "summary").text


def test_the_slider_changes_the_plane(served):
    server, d, path = served
    before = d.find_element("id", "planeLabel").text
    image = d.execute_script("return document.getElementById('plane2d').toDataURL()")
    d.execute_script("const s = document.getElementById('slider'); s.value = 2; s.dispatchEvent(new Event('input'))")
    after = d.find_element("id", "planeLabel").text
    assert after.startswith("plane 2 at 10 mm") and after != before
    assert d.execute_script("return document.getElementById('plane2d').toDataURL()") != image


def test_a_view_added_shows_within_two_seconds(served, seed_views):
    server, d, path = served
    before = d.find_element("id", "completeness").text
    with ModelDatabase.open(path) as db:
        db.add(seed_views[2])
        now = db.model().completeness
    t0 = time.time()
    wait(d, "return document.body.dataset.views === '3'", timeout=2.0)
    assert time.time() - t0 < 2.0
    text = d.find_element("id", "completeness").text
    assert text == f"completeness {100 * now:.2f}%" and text != before
    assert errors(d) == []


def test_the_exported_page_opens_offline(two_views_db, tmp_path):
    from crossview.cli.main import main

    html = tmp_path / "seed.html"
    assert main(["export", str(two_views_db), "--html", str(html), "-q"]) == 0
    d = browser(offline=True)
    try:
        d.get(html.as_uri())
        wait(d, "return document.body.dataset.ready")
        assert errors(d) == []
        with ModelDatabase.open(two_views_db, readonly=True) as db:
            completeness = db.model().completeness
        assert d.find_element("id", "completeness").text == f"completeness {100 * completeness:.2f}%"
        assert np.abs(screenshot(d)[:400, :400] - 255).sum(axis=2).max() > 60
    finally:
        d.quit()


def test_the_server_serves_only_its_own_files_read_only(two_views_db):
    from crossview.viewer import ViewerServer

    before = two_views_db.read_bytes()
    server = ViewerServer(two_views_db, port=0).start()
    try:
        assert server.httpd.server_address[0] == "127.0.0.1"
        get = lambda p: urllib.request.urlopen(server.url.rstrip("/") + p, timeout=10)
        assert get("/assets/three.module.min.js").status == 200
        assert get("/model.json").status == 200
        for path in ("/../../../etc/passwd", "/assets/../server.py", "/assets/../../database/store.py",
                     "/assets/%2e%2e/page.py", "/page.html", "/data.py", "/" + two_views_db.name):
            with pytest.raises(urllib.error.HTTPError) as err:
                get(path)
            assert err.value.code == 404, path
    finally:
        server.close()
    assert two_views_db.read_bytes() == before
    assert sorted(p.name for p in two_views_db.parent.iterdir()) == [two_views_db.name]
