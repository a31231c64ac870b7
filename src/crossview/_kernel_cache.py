"""numba's cache kept consistent across the kernel modules.

numba invalidates a cached kernel when its own source file changes, not when a function it
calls (and inlines) from another file does: after an edit or a ``git pull`` that changes only
``sections/_pixels.py``, ``sections/_tracing.py``'s cached kernels would still run the old
``cell_state``. So the kernel modules' contents are hashed together at import, and when the
hash differs from the one the cache was made with, crossview's cached kernels are removed
(numba compiles them again at their first call).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

#: The modules that hold numba kernels (tests/test_first_run.py checks the list is whole).
KERNEL_MODULES = ("display/horizon.py", "model/_absorb_screen.py", "model/_close_walk.py", "model/_kernels.py",
                  "model/_merge_walk.py", "model/_quad_overlap.py", "model/_ray_walls.py", "model/carving.py",
                  "model/pieces.py", "planning/occlusion.py", "rangeimage/readers/ply.py", "rbuffer/_kernels.py",
                  "rbuffer/_stripe.py", "sections/_pixels.py", "sensors/_cones.py", "sections/_tracing.py")
STAMP = "crossview-kernels.sha256"


def sources_digest(package: Path) -> str:
    h = hashlib.sha256()
    for rel in KERNEL_MODULES:
        try:
            h.update((package / rel).read_bytes())
        except OSError:
            h.update(b"?")
    return h.hexdigest()


def guard(package: Path) -> bool:
    """Remove the package's cached kernels if the kernel sources changed since they were
    cached; True when it removed some. Quiet and harmless where nothing can be written."""
    stamp = package / "__pycache__" / STAMP
    digest = sources_digest(package)
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    removed = False
    for rel in KERNEL_MODULES:
        cache = (package / rel).parent / "__pycache__"
        for f in cache.glob(f"{Path(rel).stem}.*.nb[ic]") if cache.is_dir() else ():
            try:
                f.unlink()
                removed = True
            except OSError:
                pass
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f".{STAMP}.{os.getpid()}")
        tmp.write_text(digest)
        tmp.replace(stamp)
    except OSError:
        pass
    return removed
