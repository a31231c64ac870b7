"""Tidying a plane's pieces after a merge: joining ends, dropping duplicates, splicing.

After each merge (:func:`~crossview.model.pieces.merge_curve`) a plane's pieces are
tidied: ends within the join tolerance are joined, or closed into a loop, also where
both ends overshot the point where they meet (:func:`close_small_gaps`); open pieces
that another piece already covers are folded into it (:func:`absorb_redundant`);
fragments running alongside a closed loop are absorbed as misregistered copies, or,
outside the loop and seen through by no view, spliced into it
(:func:`absorb_alongside_loops`). docs/model.md gives the rules and their figures.
"""

from __future__ import annotations

import itertools
import math
from typing import NamedTuple

import numpy as np
import shapely

from ..errors import InputError
from ..geometry.polyline import signed_area
from ._close_walk import ZONE_MAX, SPUR, SPUR_SHARE, TOL_SCALE, join_screen, overshoot_kernel
from ._kernels import any_far, redundancy_candidates
from .pieces import SAME_WAY, Piece, concat_pieces, as_f64, merge_curve

__all__ = ["close_small_gaps", "absorb_redundant", "absorb_alongside_loops"]


def absorb_redundant(pieces: list, fresh=None, start: int | None = None) -> list:
    """Drop open pieces that another piece already covers (every point within the joint tolerance).

    Their information is folded into the covering piece first. Fragments of a
    few points (noise near an edge) are judged by nearness alone. ``fresh`` (a
    function of a piece, default: every piece is) says which pieces changed since
    the plane was last tidied: a piece that did not, with no changed piece near it,
    was judged then and is not judged again. ``start``: the first piece the loop would
    fold or drop work on, found by the merge kernel's screen
    (:func:`~crossview.model._absorb_screen.first_redundant`); the candidates before it are
    passed over unchanged either way.
    """
    out = list(pieces)
    if len(out) < 2 or all(q.closed for q in out):
        return out  # (nothing open to be covered, or nothing to cover it)
    todo = [c for c in _redundancy_candidates(out, _fresh_flags(out, fresh)) if start is None or c >= start][::-1]
    reaches = None  # each piece's 3 sigma + 2 footprints, for the pieces as ``out`` holds them now
    while todo:
        a = int(todo.pop())
        p = out[a]
        if reaches is None:
            reaches = [3.0 * float(q.sig.max()) + 2.0 * float(q.fp.max()) if len(q) >= 2 else None for q in out]
        use = [b for b, q in enumerate(out) if b != a and len(q) >= 2]
        others = [out[b] for b in use]
        reach = max(reaches[b] for b in use)
        thresh = 3.0 * float(p.sig.max()) + 2.0 * float(p.fp.max()) + reach
        starts = np.array([0, *itertools.accumulate(len(q) for q in others)], np.int64)
        if not any_far(as_f64(p.pts), as_f64(np.concatenate([q.pts for q in others])), starts,
                       np.array([q.closed for q in others]), thresh, -2.0, 0):
            # (on twins: a merge that is not kept leaves the pieces as they were)
            merged, grown = merge_curve([q.twin() for q in others], p)
            if grown == 0.0 and len(merged) == len(others):
                out = merged  # p added nothing: it was redundant (and is folded in); all are twins
                todo = list(_redundancy_candidates(out, [True] * len(out))[::-1])
                reaches = None
            elif len(p) < ALONGSIDE_MIN_WAY and len(merged) > len(others) and grown < thresh:
                # a fragment too short for its tangents to say which way it runs, beside the
                # others all along, that the merge (which needs the tangents to agree) kept
                # apart for less new contour than the tolerance: noise, judged by nearness
                # (left, the gaps would pair the others' ends through it)
                out = [q for b, q in enumerate(out) if b != a]
                todo = list(_redundancy_candidates(out, [True] * len(out))[::-1])
                reaches = None
    return out


def _box(p: Piece) -> np.ndarray:
    q = np.asarray(p.pts)
    return np.concatenate([q.min(axis=0), q.max(axis=0)]).astype(np.float64)


def _fresh_flags(pieces: list, fresh) -> list:
    return [True] * len(pieces) if fresh is None else [bool(fresh(p)) for p in pieces]


def _redundancy_candidates(pieces: list, new: list) -> np.ndarray:
    """Indices of the open pieces worth testing for redundancy, ascending: those that changed
    or lie near a piece that did, and whose two ends and middle each lie within reach of some
    other piece's box (a point farther than that from a piece's box is farther from each of
    its segments). The reach is the piece's own 3 sigma + 2 footprints plus the largest of
    the others' (the kernel: :func:`~crossview.model._kernels.redundancy_candidates`)."""
    if len(pieces) < 2:
        return np.zeros(0, np.int64)
    off = np.array([0, *itertools.accumulate(len(q) for q in pieces)], np.int64)  # (np.cumsum of a list: 6 us more)
    return redundancy_candidates(as_f64(np.concatenate([q.pts for q in pieces], dtype=np.float64)),
                                 as_f64(np.concatenate([q.sig for q in pieces], dtype=np.float64)),
                                 as_f64(np.concatenate([q.fp for q in pieces], dtype=np.float64)), off,
                                 np.array([q.closed for q in pieces], bool), np.array(new, bool))


def close_small_gaps(pieces: list, tol_scale: float = TOL_SCALE, fresh=None) -> list:
    """Close a piece whose tail lies within its ends' tolerance of its own head; join
    tail-to-head neighbours. Where the ends themselves are farther apart but the last and
    first stretches of one tolerance's length pass within it (a silhouette's mixed pixels
    running past a tip, both ends overshooting), the overshoots are cut and the rest joined.

    ``fresh`` (a function of a piece; default: every piece is) says which pieces changed
    since the plane was last tidied: pairs of unchanged pieces were judged then.

    A view's fusion runs this rule in the merge's kernel call
    (:func:`~crossview.model._close_walk.finish_view`, the same tests in the same order) and
    calls it here only for the planes a spur's polygon test decides, and after carving."""
    out = list(pieces)
    known = {}  # id -> (piece, its end values): pieces the loop did not replace keep theirs
    if len(out) <= _SCREEN_MAX and not _may_join(out, known, tol_scale, fresh):
        return out
    changed = True
    while changed:
        changed = False
        # (head x, head y, head fp, head sig, tail x, tail y, tail fp, tail sig) as floats: scalar work
        ends = []
        for p in out:
            k = known.get(id(p))
            if k is None or k[0] is not p:
                k = known[id(p)] = (p, None if p.closed or len(p) < 2 else _end_values(p))
            ends.append(k[1])
        self_tol = np.array([_join_tol(e, e, tol_scale) if e is not None else -np.inf for e in ends])
        self_gap = np.array([math.hypot(e.tx - e.hx, e.ty - e.hy) if e is not None else np.inf for e in ends])
        # each pass's pieces with something to try (todo): a chance to close on themselves
        # (own), or heads near their tail; pairs of unchanged pieces were judged before
        gaps, tols, owns, todos = join_screen(_ends_rows(ends), float(tol_scale),
                                              np.array(_fresh_flags(out, fresh), bool),
                                              np.array([len(p) for p in out], np.int64), self_tol, self_gap, SPUR)
        for trim in (False, True):
            own = owns[int(trim)]
            for a in np.flatnonzero(todos[int(trim)]).tolist():
                p, e = out[a], ends[a]
                tol, gap = float(self_tol[a]), float(self_gap[a])
                if own[a] and p.length > 4 * tol:
                    if not trim:
                        cut = (len(p) - 1, 0) if not _doubles_back(p, p, e.hfp + e.tfp) else None
                    else:  # overshoots: ends within 3 tol; a spur's tip within its length of the other end
                        cut = _overshoots(p, p, tol) if gap <= 3 * tol else None
                        if cut is None:
                            cut = _spur_cut(p, tol)
                    if cut is not None:
                        q = p.sub(cut[1], cut[0] + 1)
                        out[a] = Piece(q.pts, q.w, q.fp, q.sig, True, "", "")
                        changed = True
                        break
                # the heads near enough to this tail (all pairs at once: scalar work per pair was
                # most of the fusion's time on planes holding many fragments)
                near = np.flatnonzero(gaps[a] <= (3 * tols[a] if trim else tols[a]))
                for b in near.tolist():
                    q, f = out[b], ends[b]
                    tol = _join_tol(e, f, tol_scale)
                    if trim:
                        cut = _overshoots(p, q, tol)
                    else:
                        cut = None if _doubles_back(p, q, e.tfp + f.hfp) else (len(p) - 1, 0)
                    if cut is not None:
                        head, tail = p.head, q.tail
                        out[a] = concat_pieces([p.sub(0, cut[0] + 1), q.sub(cut[1], len(q))])
                        out[a].head, out[a].tail = head, tail
                        del out[b]
                        changed = True
                        break
                if changed:
                    break
            if changed:
                break
    return out


#: Planes of at most this many pieces are screened in scalar Python first (the screen's pairs
#: grow as the square of the pieces; the arrays' fixed cost is about that of 8 x 8 pairs).
_SCREEN_MAX = 8


def _may_join(pieces: list, known: dict, scale: float, fresh) -> bool:
    """Whether :func:`close_small_gaps` may find anything to close or join: a screen in
    scalar Python over the open pieces' ends (a plane holds a few; the array work the rule
    does for each candidate cost more than the screen on planes with nothing to do). It is
    looser than every test the rule makes (the larger of its two reaches, a margin of 1e-9 for
    hypot's last bit), so a plane it lets go has nothing the rule would do. ``known`` receives
    the open pieces' end values, as the rule keeps them (it checks each entry's piece)."""
    ends, new = [], []
    for p in pieces:
        if p.closed or len(p) < 2:
            continue
        e = known[id(p)] = (p, _end_values(p))
        ends.append((e[1], len(p) >= 3))
        new.append(fresh is None or bool(fresh(p)))
    loose = 1.0 + 1e-9
    for a, (e, big) in enumerate(ends):
        if not big:
            continue  # (the rule acts on pieces of three points or more)
        if new[a] and math.hypot(e.tx - e.hx, e.ty - e.hy) <= (SPUR + 1) * _join_tol(e, e, scale) * loose:
            return True
        for b, (f, _) in enumerate(ends):
            if b != a and (new[a] or new[b]) and \
                    math.hypot(e.tx - f.hx, e.ty - f.hy) <= 3 * _join_tol(e, f, scale) * loose:
                return True
    return False


def _ends_rows(ends: list) -> np.ndarray:
    """(n, 8) float64: the :class:`_Ends` as rows, NaN for a piece without ends."""
    return np.array([_NO_ENDS if e is None else e for e in ends], np.float64).reshape(-1, 8)


_NO_ENDS = (np.nan,) * 8


def _doubles_back(p: Piece, q: Piece, slack: float) -> bool:
    """Whether the step from ``p``'s tail to ``q``'s head runs back, by more than ``slack``,
    against the way both ends travel (their last and first three segments): a join that
    would fold the contour onto itself (a redundant fragment lying behind the tail)."""
    a, b = p.pts, q.pts
    gx, gy = float(b[0, 0]) - float(a[-1, 0]), float(b[0, 1]) - float(a[-1, 1])
    k = min(3, len(a) - 1)
    tx, ty = float(a[-1, 0]) - float(a[-1 - k, 0]), float(a[-1, 1]) - float(a[-1 - k, 1])
    k = min(3, len(b) - 1)
    hx, hy = float(b[k, 0]) - float(b[0, 0]), float(b[k, 1]) - float(b[0, 1])
    back_t = (gx * tx + gy * ty) < -slack * math.hypot(tx, ty)
    back_h = (gx * hx + gy * hy) < -slack * math.hypot(hx, hy)
    return back_t and back_h


def _join_tol(e: "_Ends", f: "_Ends", scale: float = TOL_SCALE) -> float:
    """The join tolerance from the tail of the piece with end values ``e`` to the head of the
    one with ``f`` (:class:`_Ends`): ``scale`` times the two footprints plus three of
    their combined sigmas, each sigma at most its footprint.

    An end seen at grazing incidence has a large sigma (the range error over the cosine: a
    weight that says "trust me less"), but where along the contour it lies is known to about
    a footprint. Uncapped, noisy views' silhouette ends reached 6-8 mm, and a loop closed
    across a stretch no view had seen yet kept that chord when later views saw it (the
    fusion's result then depended on the order of the views: tests/test_view_order.py)."""
    return scale * (e.tfp + f.hfp) + 3 * math.hypot(min(e.tsig, e.tfp), min(f.hsig, f.hfp))


class _Ends(NamedTuple):
    """A piece's two end points with their footprints and sigmas, as floats (scalar work)."""

    hx: float
    hy: float
    hfp: float
    hsig: float
    tx: float
    ty: float
    tfp: float
    tsig: float


def _end_values(p: Piece) -> _Ends:
    a, f, g = p.pts, p.fp, p.sig
    return _Ends._make((float(a[0, 0]), float(a[0, 1]), float(f[0]), float(g[0]),  # (_make: no keyword parsing)
                        float(a[-1, 0]), float(a[-1, 1]), float(f[-1]), float(g[-1])))


def _overshoots(p: Piece, q: Piece, tol: float, reach: float | None = None):
    """(i, j): the closest pair of a vertex of ``p``'s last stretch (``tol`` long along the
    piece) and one of ``q``'s first (``reach``, default ``tol``, long), when within ``tol`` of
    each other, leaving each piece at least three points; else None."""
    m = ZONE_MAX
    # the end zones are a few points long: never walk whole pieces
    i, j = overshoot_kernel(as_f64(p.pts[-m:]), as_f64(q.pts[:m]), float(tol), float(tol if reach is None else reach),
                             len(p), len(q), p is q)
    return None if i < 0 else (int(i), int(j))


def _spur_cut(p: Piece, tol: float):
    """(i, j) closing ``p`` on itself where one end's last stretch (``tol`` long) meets the
    piece within ``tol`` up to SPUR tolerances from the other end, and what is cut off there
    sticks out of the loop's material (a spur: a near-tangent plane's crossings wandering off
    where the scans disagree about the surface's height by a fraction of a millimetre);
    else None. Of two such cuts the shorter is taken."""
    best = None
    n = len(p)
    if n < 9:
        return None
    length = p.length
    for head_side in (True, False):
        # the spur at the head: the tail's last stretch meets the first SPUR tolerances
        ends = p if head_side else _reversed(p)
        cut = _overshoots(ends, ends, tol, reach=min(SPUR * tol, SPUR_SHARE * length))
        if cut is None:
            continue
        i, j = cut if head_side else (n - 1 - cut[1], n - 1 - cut[0])
        spur = as_f64(p.pts[:j] if head_side else p.pts[i + 1:])
        if len(spur) < 2:
            continue
        loop = as_f64(p.pts[j:i + 1])
        ccw = signed_area(loop) > 0
        outside = _inside_polygon(spur, loop) != ccw
        if np.mean(outside) <= 0.5:
            continue
        # a strand running alongside the loop everywhere is a second copy of its stretch (the
        # splice's business, after carving), not a spur
        joint = 2.0 * (3.0 * float(np.median(p.sig)) + float(np.median(p.fp)))  # (the piece against itself)
        if not any_far(spur, loop, np.array([0, len(loop)], np.int64), np.array([True]), ALONGSIDE * joint,
                       -2.0, 0):
            continue
        if best is None or len(spur) < best[0]:
            best = (len(spur), (i, j))
    return None if best is None else best[1]


def _is_spur(p: Piece, pieces: list, loops: list, joint: float, geo: dict | None = None) -> bool:
    """Whether open fragment ``p`` is a spur of one of ``loops``: at most SPUR join tolerances
    (and a tenth of the loop) long, one end on the loop, the other ending in nothing (no other
    open piece's end within the join tolerance), most of it out of the loop's material."""
    e = _end_values(p)
    tol = _join_tol(e, e)
    k = _outside_of(p, loops, joint, geo)
    if k is None or p.length > min(SPUR * tol, SPUR_SHARE * loops[k].length):
        return False
    ring = _loop_geometry(loops[k], geo)[1]
    on_loop = shapely.distance(shapely.points(np.array([[e.hx, e.hy], [e.tx, e.ty]])), ring) <= tol
    if on_loop[0] == on_loop[1]:
        return False
    x, y = (e.tx, e.ty) if on_loop[0] else (e.hx, e.hy)
    for q in pieces:
        if q is p or q.closed or len(q) < 2:
            continue
        if min(math.hypot(*(as_f64(q.pts[0]) - (x, y))), math.hypot(*(as_f64(q.pts[-1]) - (x, y)))) <= tol:
            return False
    return True


def _reversed(p: Piece) -> Piece:
    return Piece(p.pts[::-1], p.w[::-1], p.fp[::-1], p.sig[::-1], False, p.tail, p.head)



#: How many joint tolerances from a closed loop a parallel open fragment may run and still be
#: taken as a duplicate of it (misregistered views of one stretch of surface).
ALONGSIDE = 4.0


#: Fragments with fewer points are judged alongside a loop by nearness alone (their tangents are noise).
ALONGSIDE_MIN_WAY = 16


def absorb_alongside_loops(pieces: list, scale: float = ALONGSIDE, outside: str = "absorb", fresh=None) -> list:
    """Drop open pieces that run alongside a closed loop of the plane, the same way, within
    ``scale`` joint tolerances everywhere.

    A loop closed by several views is their consensus; a fragment running parallel to it a
    little beyond the merge tolerance is one view's misregistered (or mixed-pixel) copy of the
    same stretch. Fragments running the other way (the far face of a thin wall) are kept.

    ``outside`` says what becomes of a fragment alongside a loop but outside its material (on
    the side the loop calls empty): ``"absorb"`` it like the others, ``"keep"`` it (the
    views' free space has not judged it yet), or ``"splice"`` it into the loop in place of the
    stretch it runs beside. The model is the union of what the views saw: a surface a view
    measured outside a loop, and no view saw through, is the object's; the loop's stretch
    inside it is a misregistered or short-cut copy.

    ``fresh`` (a function of a piece; default: every piece is) says which pieces changed
    since the plane was last tidied: a fragment that did not, beside loops that did not, was
    judged then (and, when splicing, so was every fragment of a plane where nothing changed).
    """
    if outside not in _OUTSIDE:
        raise InputError(f"outside: {outside!r} is not one of {', '.join(_OUTSIDE)}")
    loops = [q for q in pieces if q.closed and len(q) >= 3]
    if not loops or all(p.closed for p in pieces):
        return pieces
    new = _fresh_flags(pieces, fresh)
    if not any(new):
        return pieces
    judged = set()  # unchanged fragments whose verdict cannot have changed: nothing near them did
    if not any(f for q, f in zip(pieces, new) if q.closed):
        stale = [q for q, f in zip(pieces, new) if not f and not q.closed and len(q) >= 2]
        if outside != "splice":
            judged = {id(q) for q in stale}
        elif stale:  # a spur's verdict also looks at the other pieces' ends: those near must not have changed
            changed = np.array([_box(q) for q, f in zip(pieces, new) if f and len(q)]).reshape(-1, 4)
            for q in stale:
                b, d = _box(q), SPUR * _join_tol(_end_values(q), _end_values(q))
                if not np.any((changed[:, 0] <= b[2] + d) & (changed[:, 2] >= b[0] - d)
                              & (changed[:, 1] <= b[3] + d) & (changed[:, 3] >= b[1] - d)):
                    judged.add(id(q))
    starts = np.zeros(len(loops) + 1, np.int64)
    np.cumsum([len(q) for q in loops], out=starts[1:])
    P = np.concatenate([q.pts for q in loops]).astype(np.float64)
    flags = np.ones(len(loops), bool)
    reach = max(3.0 * float(q.sig.max()) + float(q.fp.max()) for q in loops)
    boxes = np.array([_box(q) for q in loops])
    out = []
    spliced = {}
    geo = {}
    for p in pieces:
        if not p.closed and len(p) >= 2 and id(p) not in judged:
            # beyond reach of every loop's box: neither alongside one nor a spur of one
            e = _end_values(p)
            d = max(scale * (3.0 * float(p.sig.max()) + float(p.fp.max()) + reach), _join_tol(e, e))
            b = _box(p)
            if not np.any((boxes[:, 0] <= b[2] + d) & (boxes[:, 2] >= b[0] - d)
                          & (boxes[:, 1] <= b[3] + d) & (boxes[:, 3] >= b[1] - d)):
                out.append(p)
                continue
            joint = 3.0 * float(np.median(p.sig)) + float(np.median(p.fp)) + reach
            if not any_far(as_f64(p.pts), as_f64(P), starts, flags, scale * joint, SAME_WAY, ALONGSIDE_MIN_WAY):
                if outside == "absorb" or len(p) < _SPLICE_MIN:
                    continue
                k = _outside_of(p, loops, joint, geo)
                if k is None:
                    continue
                if outside == "keep":
                    out.append(p)
                    continue
                loop = spliced.get(k, loops[k])
                done = _splice(loop, p, scale * joint)
                if done is not None:
                    spliced[k] = done
                continue
            if outside == "splice" and _is_spur(p, pieces, loops, joint, geo):
                continue
        out.append(p)
    if spliced:
        by_id = {id(q): spliced[k] for k, q in enumerate(loops) if k in spliced}
        out = [by_id.get(id(q), q) for q in out]
    return out


_OUTSIDE = ("absorb", "keep", "splice")
#: Fragments with fewer points are absorbed, never spliced (their side of the loop is noise:
#: splicing fragments of 4+ points made 32 bunny loops stray > 0.5 mm, against 27).
_SPLICE_MIN = ALONGSIDE_MIN_WAY


def _outside_of(p: Piece, loops: list, joint: float, geo: dict | None = None):
    """The loop that fragment ``p`` runs outside of (most of its points out of that loop's
    material, farther than ``joint`` from it), or None. ``geo`` caches the loops' shapely
    geometry over one tidying pass (the loops do not change during it)."""
    q = as_f64(p.pts)
    mid = q[len(q) // 2]
    k = int(np.argmin([np.min(np.hypot(*(as_f64(L.pts) - mid).T)) for L in loops]))
    polygon, ring, ccw = _loop_geometry(loops[k], geo)
    inside = shapely.contains_xy(polygon, q[:, 0], q[:, 1])
    out_of_material = inside != ccw  # a CCW outline holds its inside, a CW hole its outside
    d = shapely.distance(shapely.points(q), ring)
    if np.mean(out_of_material & (d > joint)) > 0.5:
        return k
    return None


def _loop_geometry(loop: Piece, geo: dict | None):
    """(prepared polygon, prepared ring, counter-clockwise) of a closed piece."""
    key = (id(loop), id(loop.pts))
    if geo is not None and key in geo:
        return geo[key][1:]
    L = as_f64(loop.pts)
    polygon, ring = shapely.Polygon(L).buffer(0), shapely.LinearRing(L)
    shapely.prepare(polygon)
    shapely.prepare(ring)
    value = (loop, polygon, ring, signed_area(L) > 0)  # (holding the loop keeps its id unique)
    if geo is not None:
        geo[key] = value
    return value[1:]


def _inside_polygon(q: np.ndarray, L: np.ndarray) -> np.ndarray:
    return shapely.contains_xy(shapely.Polygon(L).buffer(0), q[:, 0], q[:, 1])


def _splice(loop: Piece, frag: Piece, reach: float):
    """``loop`` with the stretch between the vertices nearest ``frag``'s ends replaced by
    ``frag`` (which runs the loop's way), or None when that stretch is not one ``frag`` runs
    beside (its ends farther than ``reach``, or much longer than ``frag``)."""
    L = as_f64(loop.pts)
    n = len(L)
    d0 = np.hypot(*(L - as_f64(frag.pts[0])).T)
    d1 = np.hypot(*(L - as_f64(frag.pts[-1])).T)
    i0, i1 = int(np.argmin(d0)), int(np.argmin(d1))
    if d0[i0] > reach or d1[i1] > reach:
        return None
    seg = np.hypot(*(np.roll(L, -1, axis=0) - L).T)
    stretch = (np.cumsum(np.roll(seg, -i0))[(i1 - i0) % n - 1] if (i1 - i0) % n else 0.0)
    if stretch > 2.0 * frag.length + 2.0 * reach or stretch > 0.5 * seg.sum():
        return None
    keep = list((i1 + 1 + np.arange((i0 - i1 - 1) % n)) % n)  # the rest of the loop, its own way
    F = as_f64(frag.pts)
    # Loop vertices next to the junctions that would make the outline turn back on itself
    # (the replaced stretch ran inside the fragment's ends) go with the stretch.
    while len(keep) > 2 and np.dot(L[keep[0]] - F[-1], L[keep[1]] - L[keep[0]]) < 0:
        keep.pop(0)
    while len(keep) > 2 and np.dot(L[keep[-1]] - L[keep[-2]], F[0] - L[keep[-1]]) < 0:
        keep.pop()
    if len(keep) < 3:
        return None
    keep = np.array(keep)
    rest = Piece(loop.pts[keep], loop.w[keep], loop.fp[keep], loop.sig[keep])
    return concat_pieces([frag, rest], closed=True)
