"""``crossview view``'s server: the page, its assets, the model's data and a stream of changes."""

from __future__ import annotations

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from .page import asset, page_html

__all__ = ["ViewerServer"]

#: How often the server looks for a new view in the database (seconds).
POLL = 0.25


class ViewerServer:
    """Serve one model database to a browser, read-only, on ``host:port`` (127.0.0.1 by default).

    Routes: ``/`` (the page), ``/assets/NAME`` (the shipped scripts only), ``/model.json``
    (:func:`~crossview.viewer.data.model_data`), ``/events`` (server-sent events: one message
    each time the database's view count changes). Anything else is 404: no file outside these
    is ever read. Each request opens the database read-only (SQLite's write-ahead log: readers
    never hold up an add).
    """

    def __init__(self, model_path, host: str = "127.0.0.1", port: int = 0):
        from ..database import ModelDatabase

        self.path = Path(model_path)
        ModelDatabase.open(self.path, readonly=True).close()  # (a bad file: one line, before serving)
        self._cache = (None, None)
        self._lock = threading.Lock()
        server = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # (quiet: the command prints its address once)
                pass

            def do_GET(self):
                route = self.path.split("?", 1)[0]
                try:
                    if route in ("/", "/index.html"):
                        self._send(200, "text/html; charset=utf-8", page_html(None, live=True).encode())
                    elif route.startswith("/assets/"):
                        self._send(200, "text/javascript", asset(route[len("/assets/"):]))
                    elif route == "/model.json":
                        self._send(200, "application/json", server.model_json())
                    elif route == "/events":
                        self._events()
                    else:
                        self._send(404, "text/plain", b"not found\n")
                except KeyError:
                    self._send(404, "text/plain", b"not found\n")
                except (BrokenPipeError, ConnectionResetError):
                    pass

            def _send(self, code, kind, body):
                self.send_response(code)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def _events(self):
                self.send_response(200)
                self.send_header("Content-Type", "text/event-stream")
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                seen = server.views()
                beat = time.monotonic()
                while True:
                    time.sleep(POLL)
                    n = server.views()
                    if n != seen:
                        seen = n
                        self.wfile.write(f"data: {json.dumps({'views': n})}\n\n".encode())
                        self.wfile.flush()
                    elif time.monotonic() - beat > 10:  # (a comment keeps proxies and browsers from timing out)
                        self.wfile.write(b": still here\n\n")
                        self.wfile.flush()
                        beat = time.monotonic()

        self.httpd = ThreadingHTTPServer((host, port), Handler)
        self.httpd.daemon_threads = True

    @property
    def url(self) -> str:
        host, port = self.httpd.server_address[:2]
        return f"http://{host}:{port}/"

    def views(self) -> int:
        from ..database import ModelDatabase

        try:
            with ModelDatabase.open(self.path, readonly=True) as db:
                return db.view_count
        except Exception:  # (a moment the file cannot be read: the next poll tries again)
            return -1

    def model_json(self) -> bytes:
        """The model's data, built again only when the view count changed."""
        from ..database import ModelDatabase
        from .data import model_data

        with self._lock:
            with ModelDatabase.open(self.path, readonly=True) as db, db.snapshot():
                n = db.view_count
                if self._cache[0] != n:
                    self._cache = (n, json.dumps(model_data(db), allow_nan=False).encode())
            return self._cache[1]

    def serve_forever(self) -> None:
        self.httpd.serve_forever()

    def start(self) -> "ViewerServer":
        """Serve on a background thread (tests, notebooks); :meth:`close` stops it."""
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()
        return self

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
