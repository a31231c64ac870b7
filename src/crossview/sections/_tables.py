"""Marching-squares tables with a fixed orientation, built once at import.

Cell corners in image coordinates (x = column, y = row): a (0, 0), b (1, 0),
c (1, 1), d (0, 1); case bit 0..3 = corner a..d is above the level. Edges:
0 top (a-b), 1 right (b-c), 2 bottom (d-c), 3 left (a-d). Every segment is
oriented so that the "above" side lies to its left by the cross product in
(x, y): cross(Q - P, X - P) > 0 for an above point X. Consistent orientation
is what lets the tracer follow e_to of one cell into e_from of the next.
"""

from __future__ import annotations

import numpy as np

_CORNERS = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
_MIDS = np.array([[0.5, 0], [1, 0.5], [0.5, 1], [0, 0.5]], float)
_CENTRE = np.array([0.5, 0.5])
_CORNER_EDGES = ((0, 3), (0, 1), (1, 2), (2, 3))  # edges that meet at corners a, b, c, d


def _oriented(e1, e2, x):
    p, q = _MIDS[e1], _MIDS[e2]
    v, w = q - p, x - p
    return (e1, e2) if v[0] * w[1] - v[1] * w[0] > 0 else (e2, e1)


def build_segment_table() -> np.ndarray:
    """(16, 2, 2, 2) int8: [case, centre_above, segment, (e_from, e_to)], -1 = no segment."""
    table = np.full((16, 2, 2, 2), -1, np.int8)
    for case in range(1, 15):
        above = [(case >> k) & 1 for k in range(4)]
        n = sum(above)
        for centre in (0, 1):
            segs = []
            if n in (1, 3):
                odd = above.index(1) if n == 1 else above.index(0)
                x = _CORNERS[odd] if above[odd] else _CENTRE
                segs.append(_oriented(*_CORNER_EDGES[odd], x))
            elif case in (5, 10):  # saddles: a & c, or b & d above
                cut = [k for k in range(4) if above[k] != centre]
                for k in cut:
                    x = _CENTRE if centre else _CORNERS[k]
                    segs.append(_oriented(*_CORNER_EDGES[k], x))
            else:  # two adjacent corners above: one segment across the cell
                ks = [k for k in range(4) if above[k]]
                edges = [e for e in range(4) if sum(above[c] for c in _EDGE_CORNERS[e]) == 1]
                segs.append(_oriented(edges[0], edges[1], _CORNERS[ks[0]]))
            for s, (e1, e2) in enumerate(segs):
                table[case, centre, s] = (e1, e2)
    return table


_EDGE_CORNERS = ((0, 1), (1, 2), (3, 2), (0, 3))
_OPPOSITE = (2, 3, 0, 1)


def build_triangle_table() -> np.ndarray:
    """(4, 16, 2) int8: [missing corner, case, (e_from, e_to)] for a cell with one corner missing.

    The three valid corners form a triangle: the two edges at the missing
    corner are gone and the diagonal between its neighbours (edge 4) closes
    the triangle. The missing corner's case bit is ignored. A segment that
    reaches edge 4 ends the curve there (the data end at that diagonal).
    """
    table = np.full((4, 16, 2), -1, np.int8)
    for m in range(4):
        o = _OPPOSITE[m]
        n1, n2 = [k for k in range(4) if k not in (m, o)]
        o_edges = [e for e in range(4) if m not in _EDGE_CORNERS[e]]  # the two edges at o
        for case in range(16):
            above = [(case >> k) & 1 for k in range(4)]
            if above[n1] == above[n2]:
                if above[o] == above[n1]:
                    continue  # the level misses the triangle
                x = _CORNERS[o] if above[o] else 0.5 * (_CORNERS[n1] + _CORNERS[n2])
                seg = _oriented(*o_edges, x)
            else:
                # crosses the diagonal n1-n2 and the edge at o that joins o to the odd one out
                odd = n1 if above[n1] != above[o] else n2
                e_real = next(e for e in o_edges if odd in _EDGE_CORNERS[e])
                x = next(_CORNERS[k] for k in (o, n1, n2) if above[k])
                p, q = _MIDS[e_real], _CENTRE
                v, w = q - p, x - p
                seg = (e_real, 4) if v[0] * w[1] - v[1] * w[0] > 0 else (4, e_real)
            table[m, case] = seg
    return table


SEGMENTS = build_segment_table()
TRIANGLES = build_triangle_table()
