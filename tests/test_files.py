"""Range-image files: lossless round trips and damaged files."""

import json

import numpy as np
import pytest
from PIL import Image

import crossview as cv
from conftest import spherical_sensor


@pytest.fixture(scope="module")
def noisy_view():
    sensor = spherical_sensor([0.0, -300.0, 50.0], [0, 0, 0], rows=70, cols=90,
                              noise=cv.NoiseModel(sigma=0.05, dropout=0.1, seed=5), max_range=400.0)
    scene = cv.Scene([("ball", cv.sphere([0, 0, 0], 40)), ("cube", cv.box([30, 0, 0], [30, 30, 30]))], [sensor])
    return scene.scan()[0]


def test_npz_round_trip_is_bit_for_bit(noisy_view, tmp_path):
    p = tmp_path / "v.npz"
    noisy_view.save(p)
    back = cv.load_view(p)
    assert back == noisy_view
    assert back.ranges.tobytes() == noisy_view.ranges.tobytes()
    assert back.object_ids.tobytes() == noisy_view.object_ids.tobytes()
    assert back.incidence.tobytes() == noisy_view.incidence.tobytes()
    assert back.noise == noisy_view.noise and back.object_names == ("ball", "cube")
    # Saving the loaded view again gives the same arrays.
    back.save(tmp_path / "w.npz")
    assert cv.load_view(tmp_path / "w.npz") == noisy_view


def test_npz_is_readable_with_numpy_alone(noisy_view, tmp_path):
    p = tmp_path / "v.npz"
    noisy_view.save(p)
    with np.load(p, allow_pickle=False) as f:
        meta = json.loads(str(f["meta"]))
        assert meta["format"] == "crossview-range-image" and meta["version"] == 1
        assert meta["device"]["type"] == "spherical" and meta["units"] == "mm"
        assert f["ranges"].dtype == np.float32 and f["ranges"].shape == (70, 90)


def test_ply_keeps_the_grid(noisy_view, tmp_path):
    p = tmp_path / "v.ply"
    noisy_view.to_ply(p)
    data = p.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    assert "obj_info num_cols 90" in header and "obj_info num_rows 70" in header
    nv = int(next(h for h in header if h.startswith("element vertex")).split()[-1])
    ng = int(next(h for h in header if h.startswith("element range_grid")).split()[-1])
    assert nv == noisy_view.valid.sum() and ng == 70 * 90
    xyz = np.frombuffer(data, "<f4", count=3 * nv, offset=end).reshape(-1, 3)
    pos = end + 12 * nv
    index = []
    for _ in range(ng):
        n = data[pos]
        pos += 1
        index.append(int.from_bytes(data[pos:pos + 4], "little", signed=True) if n else -1)
        pos += 4 * n
    assert pos == len(data)
    index = np.array(index).reshape(70, 90)
    assert np.array_equal(index >= 0, noisy_view.valid)
    pts = noisy_view.points("device")
    assert np.allclose(xyz[index[noisy_view.valid]], pts[noisy_view.valid], atol=1e-4)


def test_png16_quantizes_ranges(noisy_view, tmp_path):
    p = tmp_path / "v.png"
    scale = noisy_view.to_png(p)
    img = Image.open(p)
    counts = np.asarray(img)
    assert counts.dtype == np.uint16 or img.mode.startswith("I")
    meta = json.loads(img.text["crossview"])
    assert meta["scale"] == scale and meta["quantity"] == "range"
    ok = noisy_view.valid
    assert np.all(counts[~ok] == 0)
    assert np.abs(counts[ok] * scale - noisy_view.ranges[ok]).max() <= scale / 2 + 1e-6


@pytest.mark.parametrize("damage", ["truncate", "not_zip", "no_meta", "newer", "bad_shape", "empty"])
def test_damaged_files_give_a_clear_error(noisy_view, tmp_path, damage):
    p = tmp_path / "v.npz"
    noisy_view.save(p)
    raw = p.read_bytes()
    if damage == "truncate":
        p.write_bytes(raw[: len(raw) // 2])
    elif damage == "not_zip":
        p.write_text("hello")
    elif damage == "empty":
        p.write_bytes(b"")
    else:
        with np.load(p) as f:
            arrays = {k: f[k] for k in f.files}
        meta = json.loads(str(arrays["meta"]))
        if damage == "no_meta":
            del arrays["meta"]
        elif damage == "newer":
            meta["version"] = 99
        elif damage == "bad_shape":
            arrays["ranges"] = arrays["ranges"][:10]
        if "meta" in arrays:
            arrays["meta"] = np.array(json.dumps(meta))
        np.savez(p, **arrays)
    with pytest.raises(cv.FileFormatError) as err:
        cv.load_view(p)
    msg = str(err.value)
    assert str(p) in msg and "\n" not in msg


def test_missing_file_and_missing_folder(noisy_view, tmp_path):
    with pytest.raises(cv.FileFormatError, match="not found"):
        cv.load_view(tmp_path / "nope.npz")
    with pytest.raises(cv.FileFormatError, match="does not exist"):
        noisy_view.save(tmp_path / "no" / "such" / "v.npz")


def test_failed_write_leaves_no_partial_file(noisy_view, tmp_path, monkeypatch):
    p = tmp_path / "v.npz"
    noisy_view.save(p)
    before = p.read_bytes()

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(OSError):
        noisy_view.save(p)
    assert p.read_bytes() == before
    assert [q.name for q in tmp_path.iterdir()] == ["v.npz"]
