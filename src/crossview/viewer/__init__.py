"""The viewer in the browser: the model, its gaps and planes, live while views arrive."""

from .data import model_data
from .page import page_html
from .server import ViewerServer

__all__ = ["ViewerServer", "model_data", "page_html", "write_html"]


def write_html(db, path) -> None:
    """The page with the model inside, as one file that opens offline (``export --html``)."""
    from pathlib import Path

    from .._files import atomic_write

    text = page_html(model_data(db)).encode()
    atomic_write(Path(path), lambda fh: fh.write(text))
