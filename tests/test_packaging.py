"""What an install carries: one version, its schemas, its type marker, its licence."""

import json
from importlib import metadata, resources
from pathlib import Path

import crossview as cv

ROOT = Path(__file__).resolve().parent.parent


def test_one_version_everywhere(capsys):
    from crossview.cli.main import main

    assert metadata.version("crossview") == cv.__version__
    try:
        main(["--version"])
    except SystemExit:
        pass
    assert capsys.readouterr().out.strip() == f"crossview {cv.__version__}"


def test_the_package_ships_its_schemas_and_type_marker():
    pkg = resources.files("crossview")
    names = sorted(p.name for p in (pkg / "schemas").iterdir())
    assert names == ["contours.schema.json", "gaps.schema.json", "info.schema.json", "inspection.schema.json"]
    for name in names:
        schema = json.loads((pkg / "schemas" / name).read_text())
        assert schema["$schema"].startswith("https://json-schema.org/")
    assert (pkg / "py.typed").is_file()
    assert "MIT License" in (ROOT / "LICENSE").read_text()


def test_the_viewers_scripts_are_the_pinned_ones():
    import hashlib

    from crossview.viewer.page import ASSETS, asset

    for name, digest in ASSETS.items():
        assert hashlib.sha256(asset(name)).hexdigest() == digest, name
    pkg = resources.files("crossview") / "viewer" / "assets"
    assert "MIT" in (pkg / "LICENSE-three.txt").read_text()
    assert sorted(p.name for p in pkg.iterdir()) == sorted([*ASSETS, "LICENSE-three.txt"])
