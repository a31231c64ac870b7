"""Machining from the model (docs/machining.md), proved by a cutting simulation written for the
tests: the G-code is read back from the file by a parser of its own (and by a second,
independent reader), and a flat, ball or bull tool swept along every move over a height-field
model of the stock at 0.1 mm."""

import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba import njit, prange

import crossview as cv
from crossview.machining import Tool, gcode_text, toolpaths

ROOT = Path(__file__).resolve().parent.parent
CELL = 0.1  # mm


# -- a G-code reader of the tests' own --------------------------------------------------------
_WORD = re.compile(r"([A-Z])(-?\d+(?:\.\d*)?)")


def read_gcode(text):
    """(M, 8) moves: code, x0, y0, z0, x, y, z, and for arcs the centre (cx, cy) in two more
    columns; modal G code and coordinates, comments skipped."""
    pos = [0.0, 0.0, 1e6]  # (a machine starts at its home, above everything)
    mode = None
    out = []
    for line in text.splitlines():
        line = re.sub(r"\(.*?\)", "", line).strip()
        if not line:
            continue
        words = dict((k, float(v)) for k, v in _WORD.findall(line))
        if "G" in words and int(words["G"]) in (0, 1, 2, 3):
            mode = int(words["G"])
        if not any(k in words for k in "XYZ") or mode is None:
            continue
        new = [words.get("X", pos[0]), words.get("Y", pos[1]), words.get("Z", pos[2])]
        cx = cy = math.nan
        if mode in (2, 3):
            cx, cy = pos[0] + words.get("I", 0.0), pos[1] + words.get("J", 0.0)
        out.append([mode, *pos, *new, cx, cy])
        pos = new
    return np.array(out)


# -- the height-field cut ------------------------------------------------------------------------
@njit(cache=True)
def _profile(kind, R, rc, d):
    """Height of the tool's bottom above its tip at distance d from its axis (inf outside)."""
    if d > R:
        return np.inf
    if kind == 0:
        return 0.0
    flat = R - rc
    if d <= flat:
        return 0.0
    e = d - flat
    return rc - math.sqrt(max(rc * rc - e * e, 0.0))


@njit(cache=True)
def _segment(hf, x0, y0, kind, R, rc, ax, ay, bx, by, z, code, rapid_hits):
    """Sweep the tool along one straight XY segment at the lower of its ends' heights (a ramp
    cuts no deeper than its low end); returns the deepest cut (material above the tip)."""
    H, W = hf.shape
    i0 = max(0, int((min(ay, by) - R - y0) / CELL_))
    i1 = min(H - 1, int((max(ay, by) + R - y0) / CELL_) + 1)
    j0 = max(0, int((min(ax, bx) - R - x0) / CELL_))
    j1 = min(W - 1, int((max(ax, bx) + R - x0) / CELL_) + 1)
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    deepest = 0.0
    for i in range(i0, i1 + 1):
        yy = y0 + (i + 0.5) * CELL_
        for j in range(j0, j1 + 1):
            xx = x0 + (j + 0.5) * CELL_
            t = 0.0 if L2 == 0.0 else min(1.0, max(0.0, ((xx - ax) * dx + (yy - ay) * dy) / L2))
            h = _profile(kind, R, rc, math.hypot(xx - ax - t * dx, yy - ay - t * dy))
            if h == np.inf:
                continue
            bottom = z + h
            if bottom < hf[i, j]:
                if code == 0:  # a rapid does not cut: it records how far it would have (beyond a
                    # micrometre: the arcs are swept as chords, a hair inside the true arc)
                    if hf[i, j] - bottom > 1e-3:
                        rapid_hits[0] += 1
                        deepest = max(deepest, hf[i, j] - bottom)
                else:
                    deepest = max(deepest, hf[i, j] - z)
                    hf[i, j] = bottom
    return deepest


@njit(cache=True)
def _sweep(hf, x0, y0, kind, R, rc, moves, chord, rapid_hits, depth):
    """Every move in order: lines as one segment, arcs as chords of at most ``chord``; rapids
    record where they would cut instead of cutting; per move, the deepest cut."""
    for m in range(moves.shape[0]):
        code = int(moves[m, 0])
        ax, ay, az = moves[m, 1], moves[m, 2], moves[m, 3]
        bx, by, bz = moves[m, 4], moves[m, 5], moves[m, 6]
        if code >= 2:
            cx, cy = moves[m, 7], moves[m, 8]
            r = math.hypot(ax - cx, ay - cy)
            t0 = math.atan2(ay - cy, ax - cx)
            t1 = math.atan2(by - cy, bx - cx)
            if code == 3:
                while t1 <= t0:
                    t1 += 2 * math.pi
            else:
                while t1 >= t0:
                    t1 -= 2 * math.pi
            n = max(1, int(abs(t1 - t0) * r / chord) + 1)
            deepest = 0.0
            px, py = ax, ay
            for s in range(1, n + 1):
                ang = t0 + (t1 - t0) * s / n
                qx, qy = cx + r * math.cos(ang), cy + r * math.sin(ang)
                deepest = max(deepest, _segment(hf, x0, y0, kind, R, rc, px, py, qx, qy, min(az, bz), code,
                                                rapid_hits))
                px, py = qx, qy
            depth[m] = deepest
        else:
            # a sloped move (a ramp) in pieces, each at its own lower end: the cut is then exact
            # to 0.005 mm of height (a vertical one needs none: its footprint is one)
            n = 1 if az == bz or (ax == bx and ay == by) else int(abs(bz - az) / 0.005) + 1
            deepest = 0.0
            for s in range(n):
                t0, t1 = s / n, (s + 1) / n
                deepest = max(deepest, _segment(hf, x0, y0, kind, R, rc, ax + (bx - ax) * t0, ay + (by - ay) * t0,
                                                ax + (bx - ax) * t1, ay + (by - ay) * t1,
                                                min(az + (bz - az) * t0, az + (bz - az) * t1), code, rapid_hits))
            depth[m] = deepest


CELL_ = CELL


def simulate(text, tool: Tool, stock):
    """(final height field, its origin (x0, y0), rapids that cut, deepest cut per move, moves)."""
    moves = read_gcode(text)
    x0, y0 = stock.lo[0] - tool.radius - 1, stock.lo[1] - tool.radius - 1
    W = int(math.ceil((stock.hi[0] - x0 + tool.radius + 1) / CELL))
    H = int(math.ceil((stock.hi[1] - y0 + tool.radius + 1) / CELL))
    hf = np.full((H, W), -1e9)
    ys = y0 + (np.arange(H) + 0.5) * CELL
    xs = x0 + (np.arange(W) + 0.5) * CELL
    inside = ((ys[:, None] >= stock.lo[1]) & (ys[:, None] <= stock.hi[1]) & (xs[None] >= stock.lo[0])
              & (xs[None] <= stock.hi[0]))
    hf[inside] = stock.hi[2]
    hits = np.zeros(1, np.int64)
    depth = np.zeros(len(moves))
    kind = {"flat": 0, "ball": 1, "bull": 2}[tool.kind]
    _sweep(hf, x0, y0, kind, tool.radius, tool.corner, np.ascontiguousarray(moves, np.float64), 0.2, hits, depth)
    return hf, (x0, y0), int(hits[0]), depth, moves, inside


def part_top(model, shape, origin):
    """The model's height seen from +z at each cell centre (-inf where no part): Embree rays
    straight down onto the model's mesh."""
    mesh = model.to_mesh()
    solid = cv.solids.from_triangles(mesh.vertices, mesh.faces)
    rb = cv.RBuffer([("part", solid)])
    H, W = shape
    ys = origin[1] + (np.arange(H) + 0.5) * CELL
    xs = origin[0] + (np.arange(W) + 0.5) * CELL
    X, Y = np.meshgrid(xs, ys)
    top = float(mesh.vertices[:, 2].max()) + 10
    o = np.stack([X.ravel(), Y.ravel(), np.full(X.size, top)], axis=1)
    t, _ = rb.first_hits(o, np.tile([0.0, 0.0, -1.0], (len(o), 1)))
    z = top - t
    return np.where(np.isfinite(z), z, -np.inf).reshape(H, W)


@njit(cache=True, parallel=True)
def _opening(top, prof, R):
    """Morphological opening of a height field by a tool (``prof``: the tool's bottom height
    above its tip at each offset of its footprint, inf outside): the tool resting on the part
    at every centre (dilation), then, at every cell, the lowest tool bottom over the centres
    covering it (erosion)."""
    H, W = top.shape
    rest = np.full((H, W), -np.inf)
    for i in prange(H):
        for j in range(W):
            m = -np.inf
            for a in range(-R, R + 1):
                ii = i + a
                if ii < 0 or ii >= H:
                    continue
                for b in range(-R, R + 1):
                    jj = j + b
                    if jj < 0 or jj >= W or prof[a + R, b + R] == np.inf:
                        continue
                    v = top[ii, jj] - prof[a + R, b + R]
                    if v > m:
                        m = v
            rest[i, j] = m
    out = np.full((H, W), np.inf)
    for i in prange(H):
        for j in range(W):
            m = np.inf
            for a in range(-R, R + 1):
                ii = i + a
                if ii < 0 or ii >= H:
                    continue
                for b in range(-R, R + 1):
                    jj = j + b
                    if jj < 0 or jj >= W or prof[a + R, b + R] == np.inf:
                        continue
                    v = rest[ii, jj] + prof[a + R, b + R]
                    if v < m:
                        m = v
            out[i, j] = m
    return out


def reachable(top, tool, floor):
    """The lowest height a 3-axis cut from +z can leave at each cell of the part's top, its tip
    never below ``floor`` (the stock's bottom, on the machine's table: a ball cannot reach the
    foot of a wall from below)."""
    R = int(math.ceil(tool.radius / CELL))
    o = np.arange(-R, R + 1) * CELL
    d = np.hypot(o[:, None], o[None, :])
    prof = np.array([[_profile({"flat": 0, "ball": 1, "bull": 2}[tool.kind], tool.radius, tool.corner, v)
                      for v in row] for row in d])
    t = np.where(np.isfinite(top), top, floor)
    return _opening(t, prof, R)


def penetration(model, hf, top, origin):
    """How deep the cut reached into the model (units): where a cell was cut below the part's
    top, the deepest point of the removed column inside the model, by its exact distance to
    the model's surface (a column beside a wall is cut deep, but only as far into the part
    as the tool came: a height field alone would call that the wall's height)."""
    from crossview.inspection.surface import SurfaceIndex

    mesh = model.to_mesh()
    index = SurfaceIndex(cv.solids.from_triangles(mesh.vertices, mesh.faces), spacing=0.1)
    i, j = np.nonzero(np.isfinite(top) & (top - hf > 0.02))
    if not len(i):
        return 0.0
    pts = []
    for a, b in zip(i, j):
        zs = np.arange(hf[a, b], top[a, b], 0.05)[:400]
        x, y = origin[0] + (b + 0.5) * CELL, origin[1] + (a + 0.5) * CELL
        pts.append(np.column_stack([np.full(len(zs), x), np.full(len(zs), y), zs]))
    _, d, _ = index.closest(np.vstack(pts))
    return float(max(0.0, -d.min()))


@pytest.fixture(scope="module")
def seed_model():
    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    model = cv.CrossSectionModel(cv.parse_planes("z:0.25:59.75:0.5"))
    for v in scene.scan():
        model.update(v)
    assert model.complete
    return model


@pytest.mark.parametrize("tool", [Tool("flat", 6), Tool("ball", 6), Tool("bull", 6, 1)], ids=["flat", "ball", "bull"])
def test_the_cut_never_gouges_and_finishes_within_the_level_spacing(seed_model, tool):
    """Simulated from the G-code file: no cell of the part cut by more than 0.02 mm; no rapid
    through stock; no cut deeper than the flute length; after finishing, the material left
    over the part's reachable surface within the planes' spacing (0.5 mm) plus the gouge
    tolerance, and for a ball or bull mill its facing rings' scallops (0.05 mm) and the 0.1 mm
    of height its sampled sections are kept clear by."""
    tp = toolpaths(seed_model, tool, step_down=2.0, stepover=0.45, allowance=0.3)
    text = gcode_text(tp)
    hf, origin, rapid_hits, depth, moves, inside = simulate(text, tool, tp.stock)
    top = part_top(seed_model, hf.shape, origin)
    on_part = np.isfinite(top)
    assert penetration(seed_model, hf, top, origin) <= 0.02
    assert rapid_hits == 0
    assert depth.max() <= tool.flute_length
    # leftover over the reachable surface: above the lowest the tool's bottom can reach at each
    # cell (the part's top opened by the tool's shape: what any 3-axis cut from +z leaves at
    # best), within the waterlines' spacing; a ball or bull mill adds its facing scallops
    # (0.05 mm) and the sections' sampling it keeps clear of (0.1 mm of height)
    env = reachable(top, tool, float(tp.stock.lo[2]))
    where = on_part & np.isfinite(env)
    left = (hf - env)[where]
    bound = 0.5 + (0.0 if tool.corner == 0 else 0.05 + 0.1) + 0.02
    assert np.quantile(left, 0.999) <= bound, np.quantile(left, 0.999)
    # and the stock around the part is cleared down to the allowance above the floor (a ball
    # leaves its scallops there: R - sqrt(R^2 - (stepover / 2)^2))
    around = inside & ~on_part
    s = 0.45 * tool.diameter
    scallop = tool.corner - math.sqrt(max(tool.corner ** 2 - (s / 2) ** 2, 0.0)) if tool.corner else 0.0
    assert np.median(hf[around]) <= 0.3 + scallop + 0.02


def test_arcs_end_on_their_circles_and_a_second_reader_parses_the_program(seed_model):
    from gcodeparser import parse_gcode_lines

    tp = toolpaths(seed_model, Tool("ball", 6), step_down=3.0, stepover=0.45)
    text = gcode_text(tp)
    moves = read_gcode(text)
    arcs = moves[moves[:, 0] >= 2]
    assert len(arcs) > 100  # the waterlines' lead-ins and lead-outs
    r0 = np.hypot(arcs[:, 1] - arcs[:, 7], arcs[:, 2] - arcs[:, 8])
    r1 = np.hypot(arcs[:, 4] - arcs[:, 7], arcs[:, 5] - arcs[:, 8])
    assert np.abs(r0 - r1).max() < 1e-3
    lines = list(parse_gcode_lines(text))
    motions = [ln for ln in lines if ln.command[0] == "G" and ln.command[1] in (0, 1, 2, 3)]
    assert len(motions) == len(moves)
    head = text.splitlines()[:8]
    assert any("G21" in h and "G90" in h and "G17" in h for h in head)
    assert any(re.search(r"S\d+ M3", h) for h in head) and text.rstrip().endswith("M2")


def test_an_incomplete_model_is_refused_with_its_planes(tmp_path):
    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    model = cv.CrossSectionModel(cv.parse_planes("z:0.25:59.75:0.5"))
    model.update(scene.scan_sensor(scene.sensors[0]))
    with pytest.raises(cv.ModelIncompleteError, match="gaps on"):
        toolpaths(model, Tool("flat", 6))


def test_cli_machine_writes_the_program_and_refuses_bad_options(tmp_path, seed_model):
    db = tmp_path / "seed.db"
    r = subprocess.run([sys.executable, "-m", "crossview", "model", str(ROOT / "examples" / "seed.toml"),
                        "--planes", "z:0.25:59.75:0.5", "-o", str(db), "-q"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "part.ngc"
    r = subprocess.run([sys.executable, "-m", "crossview", "machine", str(db), "--tool", "flat:6", "--step-down",
                        "3", "--stepover", "0.45", "-o", str(out), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.is_file() and out.with_suffix(".png").is_file()
    import json

    summary = json.loads(r.stdout)
    assert summary["cut_length"] > 0 and summary["minutes"] > 0
    for bad, key in ((["--tool", "cone:6"], "--tool"), (["--tool", "flat:6", "--stepover", "1.5"], "stepover"),
                     (["--tool", "flat:6", "--stock", "box:10,10,10"], "--stock")):
        r = subprocess.run([sys.executable, "-m", "crossview", "machine", str(db), *bad, "-o",
                            str(tmp_path / "bad.ngc")], capture_output=True, text=True)
        assert r.returncode == 2 and key in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not (tmp_path / "bad.ngc").exists()
