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

SEGMENTS = build_segment_table()
