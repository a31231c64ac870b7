"""The import graph runs one way (docs/architecture.md): no cycle between two modules, no
module taking another's private names, and each folder importing only the folders below it."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parent.parent / "src"

#: A folder may import the folders of lower rank only (and its own modules).
RANK = {
    "errors": 0, "limits": 0, "_version": 0,
    "_files": 1, "_workers": 1, "_kernel_cache": 1, "_numbers": 1, "geometry": 1,
    "solids": 2, "sensors": 2,
    "rbuffer": 3, "rangeimage": 3,
    "scene": 4, "sections": 4,
    "model": 5,
    "database": 6, "display": 6, "export": 6, "planning": 6,
    "viewer": 7, "inspection": 7, "machining": 7, "campaign": 7, "distributed": 7,
    "cli": 8,
    "__main__": 9, "": 9,  # the package's own __init__
}


def _module(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports():
    """(module, imported module, imported name or None, line) for every import, lazy ones
    included; imports under ``if TYPE_CHECKING:`` are annotations, not imports."""
    out = []
    for f in sorted((SRC / "crossview").rglob("*.py")):
        mod = _module(f)
        package = mod.split(".") if f.name == "__init__.py" else mod.split(".")[:-1]
        tree = ast.parse(f.read_text())
        skip = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                and getattr(node.test, "id", None) == "TYPE_CHECKING" for n in ast.walk(node)}
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package[: len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
                for a in node.names:
                    sub = f"{target}.{a.name}"
                    is_module = (SRC / Path(*sub.split("."))).with_suffix(".py").exists() or (
                        SRC / Path(*sub.split("."))).is_dir()
                    out.append((mod, sub if is_module else target, None if is_module else a.name, node.lineno))
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.startswith("crossview"):
                        out.append((mod, a.name, None, node.lineno))
    return out


def _folder(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_no_cycle_between_modules():
    graph = {}
    for a, b, _, _ in _imports():
        if a != b and b.startswith("crossview"):
            graph.setdefault(a, set()).add(b)
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in list(graph):
        if v not in index:
            visit(v)
    assert cycles == []


def test_no_module_takes_another_modules_private_names():
    bad = [(a, b, n, line) for a, b, n, line in _imports() if n and n.startswith("_") and not n.startswith("__")]
    assert bad == []


def test_folders_import_only_the_folders_below_them():
    bad = []
    for a, b, _, line in _imports():
        fa, fb = _folder(a), _folder(b)
        if fa == fb or not b.startswith("crossview"):
            continue
        if fb not in RANK or fa not in RANK:
            bad.append((a, b, line, "folder without a rank"))
        elif RANK[fb] >= RANK[fa]:
            bad.append((a, b, line))
    assert bad == []


def test_the_check_finds_a_cycle(tmp_path, monkeypatch):
    """The graph check itself can fail: two modules importing each other are a cycle."""
    pkg = tmp_path / "crossview" / "x"
    pkg.mkdir(parents=True)
    (tmp_path / "crossview" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import f\n")
    (pkg / "b.py").write_text("def f():\n    from .a import g\n")
    monkeypatch.setattr(__import__(__name__), "SRC", tmp_path)
    try:
        test_no_cycle_between_modules()
    except AssertionError:
        return
    raise AssertionError("a cycle was not found")
