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
import shapely
import pytest
from numba import njit, prange

import crossview as cv
from crossview.machining import Tool, gcode_text, part_of, toolpaths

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
def _segment(hf, x0, y0, kind, R, rc, ax, ay, bx, by, z, code, rapid_hits, r0, r1):
    """Sweep the tool along one straight XY segment at the lower of its ends' heights (a ramp
    cuts no deeper than its low end), over the rows r0..r1 - 1 only; returns the deepest cut
    (material above the tip)."""
    H, W = hf.shape
    i0 = max(r0, int((min(ay, by) - R - y0) / CELL_))
    i1 = min(r1 - 1, int((max(ay, by) + R - y0) / CELL_) + 1)
    j0 = max(0, int((min(ax, bx) - R - x0) / CELL_))
    j1 = min(W - 1, int((max(ax, bx) + R - x0) / CELL_) + 1)
    dx, dy = bx - ax, by - ay
    L2 = dx * dx + dy * dy
    deepest = 0.0
    for i in range(i0, i1 + 1):
        yy = y0 + (i + 0.5) * CELL_
        for j in range(j0, j1 + 1):
            if hf[i, j] <= z:  # (the tool's bottom is nowhere below its tip: nothing to cut)
                continue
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


@njit(cache=True, parallel=True)
def _sweep(hf, x0, y0, kind, R, rc, moves, chord, rapid_hits, depth):
    """Every move in order: lines as one segment, arcs as chords of at most ``chord``; rapids
    record where they would cut instead of cutting; per move, the deepest cut. The rows are
    cut in bands, one thread each: every cell still sees the moves in the file's order, so
    the result is the sequential one's exactly."""
    H = hf.shape[0]
    nb = 8
    hits = np.zeros(nb, np.int64)
    depths = np.zeros((nb, moves.shape[0]))
    for b in prange(nb):
        r0, r1 = b * H // nb, (b + 1) * H // nb
        ylo, yhi = y0 + r0 * CELL_ - R - CELL_, y0 + r1 * CELL_ + R + CELL_
        hb = np.zeros(1, np.int64)
        for m in range(moves.shape[0]):
            code = int(moves[m, 0])
            ax, ay, az = moves[m, 1], moves[m, 2], moves[m, 3]
            bx, by, bz = moves[m, 4], moves[m, 5], moves[m, 6]
            if code >= 2:
                cx, cy = moves[m, 7], moves[m, 8]
                r = math.hypot(ax - cx, ay - cy)
                if cy + r < ylo or cy - r > yhi:
                    continue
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
                                                    hb, r0, r1))
                    px, py = qx, qy
                depths[b, m] = deepest
            else:
                if max(ay, by) < ylo or min(ay, by) > yhi:
                    continue
                # a sloped move (a ramp) in pieces, each at its own lower end: the cut is then
                # exact to 0.005 mm of height (a vertical one needs none: its footprint is one);
                # a long one in pieces no longer than the radius (a long diagonal's bounding box
                # holds far more cells than its footprint)
                n = 1 if az == bz or (ax == bx and ay == by) else int(abs(bz - az) / 0.005) + 1
                n = max(n, int(math.hypot(bx - ax, by - ay) / R) + 1)
                deepest = 0.0
                for s in range(n):
                    t0, t1 = s / n, (s + 1) / n
                    deepest = max(deepest, _segment(hf, x0, y0, kind, R, rc, ax + (bx - ax) * t0,
                                                    ay + (by - ay) * t0, ax + (bx - ax) * t1, ay + (by - ay) * t1,
                                                    min(az + (bz - az) * t0, az + (bz - az) * t1), code, hb, r0, r1))
                depths[b, m] = deepest
        hits[b] = hb[0]
    rapid_hits[0] = hits.sum()
    for m in range(moves.shape[0]):
        depth[m] = depths[:, m].max()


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


def part_top(solid, shape, origin):
    """The solid's height seen from +z at each cell centre (-inf where none): Embree rays
    straight down onto it."""
    rb = cv.RBuffer([("part", solid)])
    H, W = shape
    ys = origin[1] + (np.arange(H) + 0.5) * CELL
    xs = origin[0] + (np.arange(W) + 0.5) * CELL
    X, Y = np.meshgrid(xs, ys)
    top = float(solid.bounds[1][2]) + 10
    o = np.stack([X.ravel(), Y.ravel(), np.full(X.size, top)], axis=1)
    t, _ = rb.first_hits(o, np.tile([0.0, 0.0, -1.0], (len(o), 1)))
    z = top - t
    return np.where(np.isfinite(z), z, -np.inf).reshape(H, W)


@njit(cache=True, parallel=True)
def _opening(top, rest_prof, prof, R):
    """Morphological opening of a height field by a tool (``prof``: the tool's bottom height
    above its tip at each offset of its footprint, inf outside): the tool resting on the part
    at every centre (dilation, by ``rest_prof``: the tool with its clearance), then, at every
    cell, the lowest tool bottom over the centres covering it (erosion)."""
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
                    if jj < 0 or jj >= W or rest_prof[a + R, b + R] == np.inf:
                        continue
                    v = top[ii, jj] - rest_prof[a + R, b + R]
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


def reachable(top, tool, floor, clearance=0.1):
    """The lowest height a 3-axis cut from +z can leave at each cell of the part's top, its tip
    never below ``floor`` (the stock's bottom, on the machine's table: a ball cannot reach the
    foot of a wall from below), the tool resting where it clears the part by ``clearance``
    sideways (a cell and the paths' sampling: in a gap barely a diameter wide, the grid alone
    would let a tool in that the exact geometry does not)."""
    kind = {"flat": 0, "ball": 1, "bull": 2}[tool.kind]
    R = int(math.ceil((tool.radius + clearance) / CELL))
    o = np.arange(-R, R + 1) * CELL
    d = np.hypot(o[:, None], o[None, :])
    cover = np.array([[_profile(kind, tool.radius, tool.corner, v) for v in row] for row in d])
    rest = np.array([[_profile(kind, tool.radius, tool.corner, min(v, tool.radius)) if v <= tool.radius + clearance
                      else np.inf for v in row] for row in d])
    t = np.where(np.isfinite(top), top, floor)
    return _opening(t, rest, cover, R)


def penetration(solid, hf, top, origin):
    """How deep the cut reached into the solid (units): where a cell was cut below the solid's
    top, the deepest point of the removed column inside it, by its exact distance to the
    solid's surface (a column beside a wall is cut deep, but only as far into the part as the
    tool came: a height field alone would call that the wall's height)."""
    from crossview.inspection.surface import SurfaceIndex

    index = SurfaceIndex(solid, spacing=1.0)
    i, j = np.nonzero(np.isfinite(top) & (top - hf > 0.02))
    if not len(i):
        return 0.0
    pts = []
    for a, b in zip(i, j):
        # (finely near the cut's floor, where the tool reached deepest, coarser above it)
        steps = np.concatenate([[0.0], 0.005 * 1.5 ** np.arange(40)])
        zs = hf[a, b] + steps[steps < top[a, b] - hf[a, b]]
        x, y = origin[0] + (b + 0.5) * CELL, origin[1] + (a + 0.5) * CELL
        pts.append(np.column_stack([np.full(len(zs), x), np.full(len(zs), y), zs]))
    pts = np.vstack(pts)
    # only points inside the solid can be a gouge (a column under an overhang runs through air
    # first): trimesh's ray test (Embree) picks them, the exact distances follow in batches
    pts = pts[solid.to_trimesh().contains(pts)]
    deepest = 0.0
    for k in range(0, len(pts), 20000):
        _, d, _ = index.closest(pts[k:k + 20000])
        deepest = max(deepest, float(-d.min()))
    return deepest


def check_cut(tp, solid, bound):
    """The acceptance lines on one program, simulated from its text: no gouge into ``solid``
    (the material to keep, machine frame) beyond 0.02 mm, no rapid through stock, no cut
    deeper than the flute length, leftover over the reachable surface within ``bound`` for
    99.9% of the cells. Returns (height field, solid's top, stock cells, leftover)."""
    tool = tp.tool
    text = gcode_text(tp)
    hf, origin, rapid_hits, depth, moves, inside = simulate(text, tool, tp.stock)
    top = part_top(solid, hf.shape, origin)
    assert penetration(solid, hf, top, origin) <= 0.02
    assert rapid_hits == 0
    assert depth.max() <= tool.flute_length
    # leftover over the reachable surface: above the lowest the tool's bottom can reach at each
    # cell (the solid's top opened by the tool's shape: what any 3-axis cut from +z leaves at
    # best, the tip never below the table)
    env = reachable(top, tool, float(tp.stock.lo[2]))
    where = np.isfinite(top) & np.isfinite(env)
    left = (hf - env)[where]
    assert np.quantile(left, 0.999) <= bound, np.quantile(left, 0.999)
    return hf, top, inside, left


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
    hf, top, inside, _ = check_cut(tp, part_of(seed_model), 0.5 + (0.0 if tool.corner == 0 else 0.05 + 0.1) + 0.02)
    on_part = np.isfinite(top)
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


def test_the_cavity_is_cut_into_the_block_without_gouging_the_mould(seed_model):
    """--cavity --flip: the seed turned over and sunk into a block (its base at the block's
    top face), cut as a pocket: the mould (the block less the part) never cut beyond 0.02 mm,
    the pocket finished within the planes' spacing, and the pocket's volume is the part's."""
    tp = toolpaths(seed_model, Tool("flat", 6), step_down=2.0, stepover=0.45, allowance=0.3, cavity=True, flip=True)
    mould = part_of(seed_model, cavity=True, stock=tp.stock, flip=True)
    part = part_of(seed_model, flip=True)
    assert abs(float(part.bounds[1][2]) - float(tp.stock.hi[2])) < 1e-9  # the parting plane
    assert float(tp.stock.lo[2]) < float(part.bounds[0][2])  # block under the pocket's floor
    hf, top, inside, _ = check_cut(tp, mould, 0.5 + 0.02)
    assert abs(tp.summary["material_removed"] - part.volume) < 1e-6 * part.volume
    # what was cut away is the pocket: the removed volume (stock top less the height field)
    # within the pocket's reachable volume and the leftover
    removed = float(np.sum(tp.stock.hi[2] - hf[inside]) * CELL * CELL)
    assert removed <= part.volume * 1.001 and removed >= part.volume * 0.97, (removed, part.volume)


def test_allow_gaps_keeps_the_unseen_as_stock_and_never_cuts_the_true_part():
    """Two views of the seed leave planes open: refused by default; with allow_gaps the
    unseen material is kept as stock, so the cut never reaches into the exact seed solid
    (not only the model's), and the open planes are reported."""
    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    model = cv.CrossSectionModel(cv.parse_planes("z:0.25:59.75:0.5"))
    for sensor in scene.sensors[:2]:
        model.update(scene.scan_sensor(sensor))
    open_planes = [k for k in range(len(model.planes)) if not model.plane_closed(k)]
    assert open_planes
    with pytest.raises(cv.ModelIncompleteError, match="allow-gaps"):
        toolpaths(model, Tool("flat", 6))
    tp = toolpaths(model, Tool("flat", 6), step_down=3.0, stepover=0.45, allow_gaps=True)
    assert [u["plane"] for u in tp.unseen] == open_planes
    assert all(u["stock_area"] > 0 for u in tp.unseen)
    # (the model spans its planes only, 0.25 to 59.75: the exact solid between them)
    truth = cv.union([solid for _, solid in scene.objects]).slab([0, 0, 1], 0.25, 59.75)
    hf, origin, rapid_hits, depth, moves, inside = simulate(gcode_text(tp), tp.tool, tp.stock)
    top = part_top(truth, hf.shape, origin)
    assert penetration(truth, hf, top, origin) <= 0.02
    assert rapid_hits == 0


BUNNY = ROOT.parent / "shared" / "data" / "stanford-bunny" / "bun.conf"


@pytest.fixture(scope="module")
def bunny_model():
    if not BUNNY.is_file():
        pytest.skip(f"{BUNNY} not found (../shared/data)")
    from crossview.rangeimage.readers import read_conf

    model = cv.CrossSectionModel(cv.parse_planes("y:0.040:0.180:0.001"))
    for v in read_conf(BUNNY):
        model.update(v)
    return model


@pytest.mark.parametrize("tool", [Tool("flat", 6), Tool("ball", 6)], ids=["flat", "ball"])
def test_the_bunny_scaled_to_100_mm(bunny_model, tool):
    """The bunny (Stanford's scans, in metres; 137 of its 141 planes closed) machined standing
    up (+y to the spindle) at 100 mm across, its open planes' unseen material kept as stock:
    no gouge, no rapid through stock, no cut deeper than the flutes, and the leftover within
    the planes' spacing at that scale (plus a round tool's facing scallops and sampling)."""
    scale = 100.0 / (1000.0 * float(np.ptp(bunny_model.bounds, axis=0).max()))
    tp = toolpaths(bunny_model, tool, step_down=2.0, stepover=0.45, allowance=0.3, up="+y", scale=scale,
                   allow_gaps=True)
    assert len(tp.unseen) == len(bunny_model.planes) - bunny_model.closed_planes
    spacing = 1000.0 * 0.001 * scale
    solid = part_of(bunny_model, up="+y", scale=scale, allow_gaps=True)
    assert 99.5 <= float(np.ptp(solid.bounds, axis=0)[1]) <= 104.5  # (the stock kept may reach 2 mm out)
    check_cut(tp, solid, spacing + (0.0 if tool.corner == 0 else 0.05 + 0.1) + 0.02)


def _box_model():
    eyes = [cv.Sensor(f"v{k}", cv.SphericalDevice(96, 96, (-15, 15), (-15, 15)),
                      cv.Pose(cv.look_at_rotation(p, [0, 0, 5], [0, 0, 1]), p))
            for k, p in enumerate([[120, 40, 60], [-120, -40, 60], [40, -120, 60], [-40, 120, 60]])]
    model = cv.CrossSectionModel(cv.parse_planes("z:0.5:9.5:1"))
    for v in cv.Scene([("part", cv.box([0, 0, 5], [30, 20, 10]))], eyes).scan():
        model.update(v)
    return model


def test_climb_and_conventional_run_the_finishing_rings_opposite_ways():
    """Climb milling with M3: the part on the tool's right, so a waterline around a boss runs
    clockwise seen from +z; conventional: counter-clockwise. Both cut the same rings."""
    model = _box_model()
    turns = {}
    for climb in (True, False):
        tp = toolpaths(model, Tool("flat", 6), step_down=5.0, stepover=0.5, climb=climb)
        kinds = np.array(tp.kinds)
        fin = tp.moves[(kinds == "finish") & np.isclose(tp.moves[:, 3], 4.5)][:, 1:3]
        assert len(fin) > 10
        x, y = fin[:, 0], fin[:, 1]
        turns[climb] = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    assert turns[True] < 0 < turns[False]
    assert abs(turns[True] + turns[False]) < 1e-6 * abs(turns[True])


def test_setups_turn_and_scale_the_part_into_the_machine_frame():
    """up="+x" puts the model's x axis to the spindle; scale doubles the part; a model in
    metres is machined in millimetres."""
    model = _box_model()
    part = part_of(model, up="+x", scale=2.0)
    ext = np.ptp(part.bounds, axis=0)
    m = np.ptp(model.bounds, axis=0)
    assert np.allclose(ext, 2.0 * m[[1, 2, 0]], rtol=1e-6)  # machine x, y, z = model y, z, x
    flipped = part_of(model, flip=True)
    assert np.allclose(flipped.bounds[1][2], -model.bounds[0][2]) and np.allclose(flipped.volume, part.volume / 8)
    with pytest.raises(cv.InputError, match="up"):
        part_of(model, up="z")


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


def test_unseen_region_holds_what_no_view_saw_empty():
    """One view of the seed from +y: on the plane z = 30.25 the space in front of the cone is
    seen empty, the cone's inside and the space behind it are not; bad bounds are refused."""
    from crossview.model import unseen_region

    scene = cv.load_scene(ROOT / "examples" / "seed.toml")
    model = cv.CrossSectionModel(cv.parse_planes("z:0.25:59.75:0.5"))
    model.update(scene.scan_sensor(scene.sensors[0]))  # (at y = 282, looking at the origin)
    k = 60  # z = 30.25: the cone's section there has radius 29.9
    region = unseen_region(model, k, [[-60, -60], [60, 60]], 1.0)
    inside = lambda x, y: bool(shapely.contains_xy(region, x, y))  # noqa: E731
    assert not inside(0.0, 45.0) and not inside(-20.0, 40.0)  # in front of the cone, seen through
    assert inside(0.0, 0.0) and inside(0.0, -45.0)  # inside it, and hidden behind it
    with pytest.raises(cv.InputError, match="bounds"):
        unseen_region(model, k, [[0, 0], [-1, 1]], 1.0)
