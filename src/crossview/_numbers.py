"""Round numbers for scales and ticks, one rule for every picture and sheet."""

from __future__ import annotations

import math

__all__ = ["nice"]


def nice(x: float) -> float:
    """The largest 1, 2 or 5 times a power of ten not above ``x`` (1 when ``x`` is not positive)."""
    if not x > 0:
        return 1.0
    p = 10.0 ** math.floor(math.log10(x))
    return max(m * p for m in (1.0, 2.0, 5.0) if m * p <= x * (1 + 1e-9))
