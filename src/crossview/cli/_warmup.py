"""The first run: the numba kernels compiled on every core before a command needs them.

numba compiles a kernel at its first call and keeps the machine code in its cache
(``__pycache__`` beside the sources when the install can write there, else numba's user-wide
cache), so a command's first run spent most of half a minute compiling one kernel after the
other, silently. When the cache lacks a kernel, :func:`ensure` says so in one line and
compiles the kernels, by their recorded signatures (``_kernel_signatures.py``), on every
core (its own process and a helper process per further core); the command then has them
compiled or loads them from the cache. ``CROSSVIEW_WARMUP=0`` turns
this off (the kernels then compile when first called, as numba does by default).

``python -m crossview.cli._warmup --record`` runs the seed example and a plan after it (and the bunny's scans
where ../shared/data is present) and rewrites ``_kernel_signatures.py`` with the signatures
the kernels were called with; tests/test_first_run.py checks that nothing the seed calls is
missing from it.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import time
from pathlib import Path

#: Compile seconds of the costly kernels on the development machine (2026-12-16; the fusion's
#: three newest measured 2026-12-21 and scaled by any_far's and _dp's times that day, 1.4x;
#: the planner's _blocked measured 2026-12-22 at 1.3 s and scaled by any_far's, 1.5-1.9x), to
#: pieces._dp_kept_many measured 2026-12-22 beside the _dp_kept it replaced, 1.25x; the merge's
#: _merge_walk.merge_view, which compiles merge_core inside it, 2026-12-24 at 14.8 s beside
#: merge_core's 5.1-6.0 s; _close_walk.finish_view measured 2026-12-24 (session 23) at 15-17 s
#: beside merge_view's 29.5 s on a machine twice as slow, so counted at half merge_view's, and
#: with absorb_redundant's screen inside it (session 24) at 22.5-26.9 s against 16.4 s, so 1.5x
#: that; the completeness' _ray_walls.ray_walls 1.3 s (session 25); to share the work out
#: evenly; the others count 0.4 s.
_COST = {"crossview.sections._tracing:trace_curves": 6.9, "crossview.model._merge_walk:merge_view": 15.0,
         "crossview.model._close_walk:finish_view": 12.0,
         "crossview.rbuffer._kernels:cull_beams": 3.0, "crossview.sections._pixels:find_active_cells": 1.9,
         "crossview.model._kernels:any_far": 1.3, "crossview.model._ray_walls:ray_walls": 1.3,
         "crossview.sections._tracing:to_plane_frames": 0.8, "crossview.rbuffer._kernels:record_hits": 0.7,
         "crossview.model._kernels:observation_weights": 0.6,
         "crossview.model.pieces:_dp_kept_many": 2.0, "crossview.model._kernels:redundancy_candidates": 1.0,
         "crossview.model._close_walk:join_screen": 0.7, "crossview.planning.occlusion:_blocked": 0.8}


def _dispatcher(key: str):
    module, name = key.split(":")
    return getattr(importlib.import_module(module), name)


def _types_namespace() -> dict:
    from numba.core import types

    ns = {n: getattr(types, n) for n in dir(types) if not n.startswith("_")}
    ns.update(bool=types.boolean, Array=types.Array)
    return ns


def _signatures(key: str, ns: dict) -> list:
    from ._kernel_signatures import SIGNATURES

    out = []
    for text in SIGNATURES.get(key, []):
        try:
            out.append(eval(text, {"__builtins__": {}}, ns))  # (our own file: numba types' reprs)
        except Exception:  # a numba whose type names differ: that kernel compiles when called
            continue
    return out


def _cached(key: str) -> bool:
    try:
        cache = _dispatcher(key)._cache
        return Path(cache._cache_file._index_path).is_file()
    except Exception:  # (numba internals moved: assume cached, compile lazily as numba does)
        return True


def _indexed(key: str) -> bool:
    """Whether numba's index file for the kernel is in the package's own ``__pycache__``,
    found without importing numba or the kernel (so that the helpers start at once); where
    the package cannot be written (numba then caches elsewhere), numba is asked."""
    module, name = key.split(":")
    src = Path(__file__).resolve().parents[1].joinpath(*module.split(".")[1:]).with_suffix(".py")
    cache = src.parent / "__pycache__"
    tag = f"py{sys.version_info.major}{sys.version_info.minor}"
    if any(cache.glob(f"{src.stem}.{name}-*.{tag}.nbi")):
        return True
    if os.environ.get("NUMBA_CACHE_DIR") or not os.access(src.parent, os.W_OK):
        return _cached(key)
    return False


def missing() -> list[str]:
    """The recorded kernels the cache does not hold yet."""
    from ._kernel_signatures import SIGNATURES

    return [k for k in SIGNATURES if not _indexed(k)]


def ensure(quiet: bool = False) -> float:
    """Compile the kernels the cache lacks, one process per core; seconds spent (0 when warm)."""
    if os.environ.get("CROSSVIEW_WARMUP", "1") == "0":
        return 0.0
    todo = missing()
    if not todo:
        return 0.0
    workers = max(1, min(2, os.cpu_count() or 1, len(todo)))
    groups = [[] for _ in range(workers)]
    load = [0.0] * workers
    for key in sorted(todo, key=lambda k: -_COST.get(k, 0.4)):  # longest first, to the least loaded
        i = load.index(min(load))
        groups[i].append(key)
        load[i] += _COST.get(key, 0.4)
    if not quiet:
        print(f"crossview: first run: compiling {len(todo)} numeric kernels on {workers} "
              f"core{'s' if workers > 1 else ''} (once; about {max(load) + 1:.0f} s)...", file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    # this process takes the first share itself (it has crossview imported already)
    procs = [subprocess.Popen([sys.executable, "-m", "crossview.cli._warmup", *g], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL) for g in groups[1:]]
    try:
        _compile(groups[0])
        for p in procs:
            p.wait()
    except KeyboardInterrupt:
        for p in procs:
            p.kill()
        raise
    seconds = time.perf_counter() - t0
    if not quiet:
        print(f"crossview: kernels compiled in {seconds:.1f} s", file=sys.stderr, flush=True)
    return seconds


def _compile(keys) -> None:
    ns = _types_namespace()
    for key in keys:
        try:
            disp = _dispatcher(key)
            for sig in _signatures(key, ns):
                if sig not in disp.signatures:  # (a kernel typed where it is defined is compiled already)
                    disp.compile(sig)
        except Exception:  # best effort: what fails here compiles when first called, as numba does
            continue


def called_signatures() -> dict:
    """{"module:kernel": [signature reprs]} of every crossview kernel called in this process so
    far (what ``--record`` writes, and what tests/test_first_run.py compares with it)."""
    import pkgutil

    import numba

    package = Path(__file__).resolve().parents[1]
    found = {}
    for info in pkgutil.walk_packages([str(package)], "crossview."):
        if info.name.endswith("__main__"):
            continue
        mod = importlib.import_module(info.name)
        for name, f in sorted(vars(mod).items()):
            if isinstance(f, numba.core.registry.CPUDispatcher) and f.__module__ == mod.__name__ and f.signatures:
                found[f"{mod.__name__}:{name}"] = [repr(s) for s in f.signatures]
    return found


def _record() -> None:
    """Run the seed, one plan after it (and the bunny where present) and write the kernels'
    signatures."""
    from ..model import CrossSectionModel
    from ..scene import load_scene
    from ..sections import parse_planes

    package = Path(__file__).resolve().parents[1]
    root = package.parents[1]
    scene = load_scene(root / "examples" / "seed.toml")
    model = CrossSectionModel(parse_planes("z:0.25:59.75:0.5"))
    views = scene.scan()
    for v in views:
        model.update(v)
    from ..planning import plan_views, ring_candidates  # (its lines of sight: crossview plan, auto)

    first = CrossSectionModel(model.planes)
    first.update(views[0])  # (after one view there are gaps to plan for)
    plan_views(first, ring_candidates([0, 0, 30], 300.0, 4, scene.sensors[0]))
    bunny = root.parent / "shared" / "data" / "stanford-bunny" / "bun.conf"
    if bunny.is_file():
        from ..rangeimage.readers import read_conf

        model = CrossSectionModel(parse_planes("y:0.040:0.180:0.001"))
        for v in read_conf(bunny)[:2]:
            model.update(v)
    found = called_signatures()
    lines = ['"""The numba kernels\' signatures a run calls (written by ``python -m crossview.cli._warmup',
             '--record``; read by _warmup.py)."""', "", "SIGNATURES = {"]
    for key, sigs in found.items():
        lines.append(f"    {key!r}: [")
        lines.extend(f"        {s!r}," for s in sigs)
        lines.append("    ],")
    lines.append("}")
    (Path(__file__).parent / "_kernel_signatures.py").write_text("\n".join(lines) + "\n")
    print(f"{len(found)} kernels, {sum(map(len, found.values()))} signatures recorded")


if __name__ == "__main__":
    if sys.argv[1:] == ["--record"]:
        _record()
    else:
        _compile(sys.argv[1:])
