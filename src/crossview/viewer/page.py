"""The viewer's page: served with its assets beside it, or one file with everything inside."""

from __future__ import annotations

import base64
import json
from importlib import resources

__all__ = ["page_html", "ASSETS"]

#: The JavaScript shipped with the package (three.js r160.1, MIT: assets/LICENSE-three.txt),
#: pinned by content: the page never fetches anything from the internet.
ASSETS = {
    "three.module.min.js": "3e690ac7d180b0aadf0891bea39eec643e29e2d3e75c99b18689518665f69ba6",
    "OrbitControls.js": "7aa4372a5ec60b49988edde81014c7361740a57962d032003ca33301c1f4edd5",
}


def asset(name: str) -> bytes:
    """One of :data:`ASSETS`' bytes (KeyError for any other name: nothing else is served)."""
    if name not in ASSETS:
        raise KeyError(name)
    return (resources.files(__package__) / "assets" / name).read_bytes()


def page_html(data: dict | None = None, live: bool = False) -> str:
    """The page. ``data`` (from :func:`~crossview.viewer.data.model_data`) embedded makes it a
    self-contained file (the scripts inlined as data: URLs, opens offline from a file); with
    ``data`` None the page fetches ``model.json`` and its scripts from the server beside it,
    and with ``live`` listens to ``events`` for new views."""
    template = (resources.files(__package__) / "page.html").read_text()
    if data is None:
        imports = {"three": "./assets/three.module.min.js", "three/addons/controls/OrbitControls.js":
                   "./assets/OrbitControls.js"}
        embedded = "null"
    else:
        url = lambda name: "data:text/javascript;base64," + base64.b64encode(asset(name)).decode()
        imports = {"three": url("three.module.min.js"), "three/addons/controls/OrbitControls.js": url("OrbitControls.js")}
        embedded = json.dumps(data, allow_nan=False).replace("</", "<\\/")
    return (template.replace("__IMPORTMAP__", json.dumps({"imports": imports}))
            .replace("__MODEL__", embedded).replace("__LIVE__", "true" if live else "false"))
