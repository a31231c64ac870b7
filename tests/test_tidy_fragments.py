"""The redundancy rule on fragments too short for their tangents to count (docs/model.md)."""

import numpy as np

from crossview.model.pieces import Piece, merge_curve
from crossview.model.tidy import absorb_redundant


def _line_piece(x0, x1, n, y=0.0, head="jump", tail="jump"):
    x = np.linspace(x0, x1, n)
    pts = np.stack([x, np.full(n, y)], axis=1)
    return Piece(pts, np.full(n, 100.0), np.full(n, 0.3), np.full(n, 0.08), False, head, tail)


def test_a_noisy_fragment_lying_on_a_piece_is_dropped_not_paired_through():
    """A few points 0.3 mm off an open piece (within the redundancy tolerance, 3 sigma + 2
    footprints each side), zigzagging so that the merge, which needs the tangents to agree,
    keeps them apart: noise. Left as a piece, the gaps would pair the piece's ends through it."""
    big = _line_piece(0.0, 100.0, 201)
    zig = np.array([[40.0, 0.30], [40.03, 0.27], [40.0, 0.07], [40.05, 0.03], [40.1, 0.08]])
    frag = Piece(zig, np.full(5, 100.0), np.full(5, 0.3), np.full(5, 0.08), False, "missing", "missing")
    merged, grown = merge_curve([big.copy()], frag)
    assert len(merged) == 2 and grown > 0  # the merge alone keeps it
    out = absorb_redundant([big, frag])
    assert len(out) == 1 and len(out[0]) == 201
    # beyond the piece's end it is contour, not noise; running the other way along a piece,
    # long enough for its tangents to count, it is a thin wall's other face
    away = Piece(zig + [63.0, 0.0], np.full(5, 100.0), np.full(5, 0.3), np.full(5, 0.08), False, "missing", "missing")
    assert len(absorb_redundant([_line_piece(0.0, 100.0, 201), away])) == 2
    face = _line_piece(50.0, 49.0, 20, y=0.3)
    assert len(absorb_redundant([_line_piece(0.0, 100.0, 201), face])) == 2
