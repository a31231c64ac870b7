"""The first run's warm-up: the recorded kernel signatures are the ones a run calls."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from crossview.cli import _warmup
from crossview.cli._kernel_signatures import SIGNATURES

ROOT = Path(__file__).resolve().parent.parent

SEED_RUN = """
import json, crossview as cv
from crossview.cli._warmup import called_signatures
scene = cv.load_scene(%r)
model = cv.CrossSectionModel(cv.parse_planes("z:0.25:59.75:0.5"))
for v in scene.scan():
    model.update(v)
print(json.dumps(called_signatures()))
""" % str(ROOT / "examples" / "seed.toml")


def test_the_seed_calls_no_kernel_signature_the_warm_up_lacks():
    """(In a process of its own: this session's other tests call kernels other ways.) A kernel
    called with a type the record lacks would be compiled again at its first call, silently."""
    # The cache warmed first, in a process of its own, as a command's first run warms it: on a
    # cold cache a kernel compiled inside another's compilation shows the signature it was
    # called with there (overshoot_kernel inside finish_view), which Python never calls, and
    # the test failed when it happened to run first.
    subprocess.run([sys.executable, "-c", "from crossview.cli._warmup import ensure; ensure(quiet=True)"],
                   check=True, cwd=ROOT, env={**os.environ, "CROSSVIEW_WARMUP": "1"})
    used = json.loads(subprocess.run([sys.executable, "-c", SEED_RUN], check=True, capture_output=True,
                                     text=True, cwd=ROOT).stdout)
    # (on a cold cache the kernels that others call show their own signatures too; the record
    # holds what Python calls, and those must all be in it)
    both = set(SIGNATURES) & set(used)  # (the record also holds what the bunny's scans call)
    assert len(both) >= 15
    lacking = {k: [s for s in used[k] if s not in SIGNATURES[k]] for k in both}
    assert {k: v for k, v in lacking.items() if v} == {}, "run python -m crossview.cli._warmup --record"
    # and no kernel the seed calls from Python is left out of the record (only kernels that
    # other kernels call, and that compile with them, may be missing from it)
    inner = _called_by_kernels()
    unrecorded = sorted(k for k in used if k not in SIGNATURES and k.split(":")[1] not in inner)
    assert unrecorded == [], "run python -m crossview.cli._warmup --record"


def _called_by_kernels() -> set:
    """The names called inside some numba kernel's source in the package."""
    import importlib
    import inspect
    import pkgutil
    import re

    import numba

    names = set()
    for info in pkgutil.walk_packages([str(ROOT / "src" / "crossview")], "crossview."):
        if info.name.endswith("__main__"):
            continue
        for f in vars(importlib.import_module(info.name)).values():
            if isinstance(f, numba.core.registry.CPUDispatcher):
                names |= set(re.findall(r"(?<!def )\b(\w+)\(", inspect.getsource(f.py_func)))  # (not its own def)
    return names


def test_every_recorded_signature_reads_back_as_numba_types():
    ns = _warmup._types_namespace()
    for key, texts in SIGNATURES.items():
        sigs = _warmup._signatures(key, ns)
        assert [repr(s) for s in sigs] == texts, key
        assert _warmup._dispatcher(key).py_func.__name__ == key.split(":")[1]


def test_warm_up_shares_the_work_and_says_so(monkeypatch, capsys):
    cold = ["crossview.model._merge_walk:merge_view", "crossview.sections._tracing:trace_curves",
            "crossview.model.pieces:_dp_kept_many"]
    monkeypatch.setattr(_warmup, "_indexed", lambda key: key not in cold)
    started, compiled = [], []

    class Child:
        def __init__(self, cmd, **kw):
            started.append(cmd[3:])

        def wait(self):
            return 0

    monkeypatch.setattr(_warmup.subprocess, "Popen", Child)
    monkeypatch.setattr(_warmup, "_compile", lambda keys: compiled.append(list(keys)))
    monkeypatch.setattr(_warmup.os, "cpu_count", lambda: 2)
    monkeypatch.setenv("CROSSVIEW_WARMUP", "1")
    assert _warmup.ensure() >= 0
    err = capsys.readouterr().err.splitlines()
    assert err[0].startswith("crossview: first run: compiling 3 numeric kernels on 2 cores") and "compiled in" in err[1]
    # the two longest apart, each process a share; every cold kernel once
    assert sorted(started[0] + compiled[0]) == sorted(cold)
    assert {"crossview.sections._tracing:trace_curves", "crossview.model._merge_walk:merge_view"} - set(compiled[0]) != set()
    monkeypatch.setenv("CROSSVIEW_WARMUP", "0")
    started.clear()
    assert _warmup.ensure() == 0.0 and started == []


def test_a_warm_cache_starts_nothing(monkeypatch):
    monkeypatch.setenv("CROSSVIEW_WARMUP", "1")
    monkeypatch.setattr(_warmup, "_indexed", lambda key: True)
    monkeypatch.setattr(_warmup.subprocess, "Popen", lambda *a, **k: pytest.fail("started a compile"))
    assert _warmup.ensure() == 0.0


def test_a_missing_input_fails_before_any_compiling(monkeypatch, capsys, tmp_path):
    from crossview.cli.main import main

    monkeypatch.setenv("CROSSVIEW_WARMUP", "1")
    monkeypatch.setattr(_warmup, "ensure", lambda quiet=False: pytest.fail("warmed up for a command that cannot run"))
    assert main(["fuse", str(tmp_path / "missing.toml"), "--planes", "z:0:10:5", "-o", str(tmp_path / "o")]) == 2
    assert "missing.toml" in capsys.readouterr().err


def test_the_kernel_modules_list_is_whole():
    from crossview import _kernel_cache

    pkg = ROOT / "src" / "crossview"
    with_kernels = sorted(str(p.relative_to(pkg)) for p in pkg.rglob("*.py") if "@njit" in p.read_text())
    assert with_kernels == sorted(_kernel_cache.KERNEL_MODULES)


def test_a_changed_kernel_source_clears_the_cached_kernels(tmp_path):
    """numba would keep a caller's cached kernel after an inlined callee's file changed."""
    from crossview import _kernel_cache

    for rel in _kernel_cache.KERNEL_MODULES:
        f = tmp_path / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text("# kernels\n")
        (f.parent / "__pycache__").mkdir(exist_ok=True)
        (f.parent / "__pycache__" / f"{f.stem}.k-10.py311.nbi").write_bytes(b"index")
        (f.parent / "__pycache__" / f"{f.stem}.k-10.py311.1.nbc").write_bytes(b"code")
    other = tmp_path / "sections" / "__pycache__" / "extract.cpython-311.pyc"
    other.write_bytes(b"pyc")
    caches = lambda: sorted(tmp_path.rglob("*.nb[ic]"))
    assert _kernel_cache.guard(tmp_path) and caches() == [] and other.exists()  # no stamp yet: cleared
    (tmp_path / "sections" / "__pycache__" / "_tracing.k-10.py311.nbi").write_bytes(b"index")
    assert not _kernel_cache.guard(tmp_path) and len(caches()) == 1  # unchanged sources: kept
    (tmp_path / "sections" / "_pixels.py").write_text("# kernels, edited\n")
    assert _kernel_cache.guard(tmp_path) and caches() == []  # an edit elsewhere clears the caller's too
