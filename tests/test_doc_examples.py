"""Every example in the documentation runs: docstrings, the README's tour, the API reference."""

import doctest
import inspect
import re
from pathlib import Path

import numpy as np
import pytest

import crossview as cv

ROOT = Path(__file__).resolve().parent.parent
PUBLIC = [n for n in cv.__all__ if inspect.isclass(getattr(cv, n)) or inspect.isfunction(getattr(cv, n))]


@pytest.mark.parametrize("name", PUBLIC)
def test_each_public_name_has_an_example_that_runs(name, monkeypatch):
    monkeypatch.chdir(ROOT)  # (examples read examples/seed.toml as the README's commands do)
    obj = getattr(cv, name)
    finder = doctest.DocTestFinder(recurse=inspect.isclass(obj))
    tests = [t for t in finder.find(obj, name, globs={}) if t.examples]
    own = [t for t in tests if t.name == name]
    assert own, f"{name}: no Examples section in its docstring"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for t in tests:
        out = []
        result = runner.run(t, out=out.append)
        assert result.failed == 0, "".join(out)


def test_the_readme_tour_runs_and_says_what_it_gets(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) >= 3
    ns = {}
    for block in blocks:
        exec(compile(block.replace('"examples/seed.toml"', repr(str(ROOT / "examples" / "seed.toml"))),
                     "README.md", "exec"), ns)
    # the comments' claims
    assert ns["v"].ranges.shape == (512, 512) and ns["v"].ranges.dtype == np.float32
    assert ns["curve"].closed is False and ns["curve"].end_reasons == ("jump", "jump")
    model = ns["model"]
    assert model.complete and model.completeness == 1.0 and model.gaps() == []
    claimed = float(re.search(r"model\.volume\s+# ([\d.]+) mm\^3", text).group(1))
    assert round(model.volume, 1) == claimed
    for name in ("view1.npz", "seed.stl", "seed.dxf"):
        assert (tmp_path / name).stat().st_size > 0


def test_the_api_reference_lists_every_public_name():
    index = (ROOT / "docs" / "api" / "index.rst").read_text()
    listed = set(re.findall(r"^   (\w+)$", index, re.M))
    assert set(PUBLIC) - listed == set()


def test_the_api_reference_builds_without_a_warning(tmp_path):
    sphinx = pytest.importorskip("sphinx.cmd.build")
    out = tmp_path / "html"
    code = sphinx.build_main(["-b", "html", "-W", "--keep-going", "-q", "-d", str(tmp_path / "doctrees"),
                              str(ROOT / "docs" / "api"), str(out)])
    assert code == 0
    page = (out / "generated" / "crossview.CrossSectionModel.html").read_text()
    assert "Examples" in page and "to_mesh" in page
