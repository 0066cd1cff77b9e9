"""``radiosity view BAKE.glb``: a local web page that shows a bake as it was baked.

The page (``radiosity/viewer/static``: three.js, vendored, with its licence) draws the glTF's
``COLOR_0`` unlit (three.js ``MeshBasicMaterial`` with vertex colours, sRGB output, no tone
mapping), first from the scene's camera (the file's camera node) and then with orbit controls; an
exposure slider re-maps the ``_RADIANCE`` attribute, and a legend shows the statistics in
``scenes[0].extras.warplight``. It reports "ready" or "error: ..." in its title.

The server (Python's :mod:`http.server`, on 127.0.0.1) serves the static files and the bake at
``/bake.glb`` (or ``/bake.gltf``); nothing else.
"""
from __future__ import annotations

import http.server
import os
import sys
import threading
import webbrowser
from importlib import resources

VIEWABLE = (".glb", ".gltf")
TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8", ".css": "text/css",
         ".glb": "model/gltf-binary", ".gltf": "model/gltf+json", ".md": "text/plain; charset=utf-8",
         "": "text/plain; charset=utf-8"}


def static_dir() -> str:
    """The folder of the viewer's page (package data of ``radiosity``)."""
    return os.fspath(resources.files("radiosity") / "viewer" / "static")


def check_viewable(path) -> str:
    """``path`` as a string when it is a glTF bake that exists; ValueError or OSError otherwise."""
    path = os.fspath(path)
    if os.path.splitext(path)[1].lower() not in VIEWABLE:
        raise ValueError(f"{path}: the viewer shows .glb or .gltf bakes")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: no such file")
    return path


def _handler(bake: str, root: str):
    bake_url = "/bake" + os.path.splitext(bake)[1].lower()

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 (http.server's name)
            url = self.path.split("?", 1)[0].split("#", 1)[0]
            if url == "/":
                url = "/index.html"
            if url == bake_url:
                path = bake
            else:
                path = os.path.realpath(os.path.join(root, url.lstrip("/")))
                if not path.startswith(os.path.realpath(root) + os.sep) or not os.path.isfile(path):
                    self.send_error(404)
                    return
            with open(path, "rb") as fh:
                data = fh.read()
            self.send_response(200)
            self.send_header("Content-Type", TYPES.get(os.path.splitext(path)[1].lower(), "application/octet-stream"))
            self.send_header("Content-Length", str(len(data)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(data)

        def log_message(self, format, *args):  # quiet: the command prints the URL once
            pass

    return Handler


def make_server(bake, port: int = 0, host: str = "127.0.0.1") -> http.server.ThreadingHTTPServer:
    """A server (not yet serving) for ``bake`` on ``host``:``port`` (0: a free port); its page is
    :func:`url`."""
    bake = os.path.abspath(check_viewable(bake))
    server = http.server.ThreadingHTTPServer((host, int(port)), _handler(bake, static_dir()))
    server.bake_url = "/bake" + os.path.splitext(bake)[1].lower()
    return server


def url(server, query: str = "") -> str:
    """The viewer page's address on ``server``, with ``file=`` pointing at the bake."""
    host, port = server.server_address[:2]
    return f"http://{host}:{port}/?file={server.bake_url.lstrip('/')}" + (f"&{query}" if query else "")


def serve(bake, port: int | None = None, open: bool = False, ready=None, quiet: bool = False) -> int:
    """Serve the viewer for ``bake`` until interrupted (Ctrl-C); prints the page's address (with
    ``quiet``, the address alone on stdout, for scripts) and, with ``open``, starts a browser on it.
    ``ready(server)`` is called once it listens (tests)."""
    server = make_server(bake, port or 0)
    address = url(server)
    if quiet:
        print(address, flush=True)
    else:
        print(f"radiosity view: {address}  (Ctrl-C to stop)", file=sys.stderr, flush=True)
    if open:
        threading.Thread(target=webbrowser.open, args=(address,), daemon=True).start()
    if ready is not None:
        ready(server)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0
