"""``radiosity view``: the server, the command, and the page in a real browser (headless Chromium,
software WebGL) against our own preview of the same camera and size.

Chromium and Node are required, never skipped: .ci/run installs them when missing (Debian
``chromium``; ``npm install --prefix tests/.node gltf-validator``)."""
from __future__ import annotations

import html
import queue
import re
import shutil
import subprocess
import threading
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import radiosity
from radiosity.tools import cli as radiosity_cli
from radiosity.tools import viewer
from raytrace.scene.loading import load_scene
from raytrace.scene.model import shipped_scene

SIZE = 128                 # preview and canvas size, pixels
WINDOW = 512               # headless Chromium lays out no narrower than ~500 px: crop the canvas
MAX_MEAN_DIFF = 3.0        # mean |browser - preview| over the image, in 8-bit sRGB steps


def chromium() -> str:
    exe = next((shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome") if shutil.which(n)), None)
    assert exe, "chromium is not installed (.ci/run installs it: apt-get install -y chromium)"
    return exe


def browse(url: str, profile, *mode: str) -> subprocess.CompletedProcess:
    """Headless Chromium on ``url`` with software WebGL (SwiftShader); ``mode``: ``--dump-dom`` or
    ``--screenshot=PATH``. Virtual time lets the page load and draw before the DOM or picture is taken."""
    cmd = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--use-angle=swiftshader",
           "--enable-unsafe-swiftshader", "--no-first-run", "--hide-scrollbars", "--mute-audio",
           f"--user-data-dir={profile}", f"--window-size={WINDOW},{WINDOW}", "--virtual-time-budget=20000",
           *mode, url]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def page_status(url: str, profile) -> tuple[str, str]:
    """The page's title ("ready" or "error: ...") and its #status text, from ``--dump-dom``."""
    dom = browse(url, profile, "--dump-dom").stdout
    title = re.search(r"<title>(.*?)</title>", dom, re.S)
    status = re.search(r'<pre id="status">(.*?)</pre>', dom, re.S)
    return (html.unescape(title.group(1)) if title else f"no page: {dom[:200]!r}",
            html.unescape(status.group(1)) if status else "")


def screenshot(url: str, profile, path) -> np.ndarray:
    r = browse(url, profile, f"--screenshot={path}")
    assert path.exists(), f"no screenshot: {r.stderr[-2000:]}"
    return np.asarray(Image.open(path).convert("RGB"), np.float64)[:SIZE, :SIZE]


@pytest.fixture(scope="module")
def bake(tmp_path_factory):
    """A small bake of the classic box (millimetres: the glTF is in metres) with its preview, and
    the viewer serving it."""
    d = tmp_path_factory.mktemp("view")
    st = radiosity.bake(shipped_scene("cornell_box_classic.toml"), d / "box.glb", max_patch_area=20000,
                        preview=d / "preview.png", preview_size=SIZE)
    server = viewer.make_server(d / "box.glb")
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield {"dir": d, "stats": st, "server": server, "profile": d / "profile",
           "url": viewer.url(server, f"ui=0&width={SIZE}&height={SIZE}")}
    server.shutdown()
    server.server_close()


def test_the_bake_is_valid_gltf_and_reads_back_with_the_scene_camera(bake, valid_gltf):
    rep = valid_gltf(bake["dir"] / "box.glb")
    assert rep["info"]["extensionsUsed"] == ["KHR_materials_unlit"] and rep["info"]["drawCallCount"] == 1
    # our own glTF reader takes the bake as a scene: its camera is the scene's, in metres
    src = load_scene(shipped_scene("cornell_box_classic.toml"))
    back = load_scene(str(bake["dir"] / "box.glb"))
    k = radiosity.gltf.metres_per_unit(src.unit)
    assert np.allclose(back.camera.position, src.camera.position * k, atol=1e-6)
    fwd = lambda c: (c.look_at - c.position) / np.linalg.norm(c.look_at - c.position)  # noqa: E731
    assert np.allclose(fwd(back.camera), fwd(src.camera), atol=1e-6)
    assert np.isclose(back.camera.fov_deg, src.camera.fov_deg)


@pytest.fixture(scope="module")
def shot(bake):
    """The page's canvas from the scene's camera, display colours."""
    return screenshot(bake["url"], bake["profile"], bake["dir"] / "screenshot.png")


def test_the_browser_shows_what_our_preview_shows(bake, shot):
    title, status = page_status(bake["url"], bake["profile"])
    assert title == "ready" and not status, (title, status)
    preview = np.asarray(Image.open(bake["dir"] / "preview.png").convert("RGB"), np.float64)
    assert shot.shape == preview.shape == (SIZE, SIZE, 3)
    assert shot.std() > 20 and shot.mean() > 20, "blank canvas"
    diff = np.abs(shot - preview).mean()
    print(f"browser vs preview: mean |difference| {diff:.2f}/255")
    assert diff <= MAX_MEAN_DIFF, diff


def test_the_exposure_slider_remaps_the_radiance(bake, shot):
    st = bake["stats"]
    same = screenshot(bake["url"] + f"&mode=radiance&exposure={st['exposure']}", bake["profile"], bake["dir"] / "r0.png")
    shown = shot
    assert np.abs(same - shown).mean() < 0.5   # the bake's exposure: the display colours again
    brighter = screenshot(bake["url"] + f"&mode=radiance&exposure={st['exposure'] + 1}", bake["profile"],
                          bake["dir"] / "r1.png")
    assert brighter.mean() > shown.mean() + 10


def test_a_missing_bake_is_reported_on_the_page(bake):
    url = bake["url"].replace("file=bake.glb", "file=nothing.glb")
    title, status = page_status(url, bake["profile"])
    assert title.startswith("error:") and "nothing.glb" in status


def test_the_server_serves_the_page_the_bake_and_nothing_else(bake):
    base = viewer.url(bake["server"]).split("?")[0]
    with urllib.request.urlopen(base) as r:
        assert r.status == 200 and b"viewer.js" in r.read()
    with urllib.request.urlopen(base + "bake.glb") as r:
        assert r.headers["Content-Type"] == "model/gltf-binary"
        assert r.read() == (bake["dir"] / "box.glb").read_bytes()
    with urllib.request.urlopen(base + "vendor/three/LICENSE") as r:
        assert b"MIT" in r.read()
    for path in ("../../../etc/passwd", "%2e%2e/%2e%2e/etc/passwd", "box.npz", "nothing.js"):
        with pytest.raises(urllib.error.HTTPError):
            urllib.request.urlopen(base + path)


def test_view_serves_until_stopped_and_prints_the_address(bake, capsys):
    started = queue.Queue()
    done = []
    t = threading.Thread(target=lambda: done.append(viewer.serve(bake["dir"] / "box.glb", ready=started.put)))
    t.start()
    server = started.get(timeout=30)
    with urllib.request.urlopen(viewer.url(server)) as r:
        assert r.status == 200
    server.shutdown()
    t.join(30)
    assert done == [0]
    assert viewer.url(server) in capsys.readouterr().err


def test_the_commands_refuse_what_the_viewer_cannot_show(tmp_path, capsys, monkeypatch, valid_gltf):
    (tmp_path / "x.ply").write_text("ply\n")
    assert radiosity_cli.main(["view", str(tmp_path / "x.ply")]) == 2
    assert radiosity_cli.main(["view", str(tmp_path / "missing.glb")]) == 2
    assert radiosity_cli.main(["bake", "--view", "-o", str(tmp_path / "b.ply"), "-q"]) == 2
    assert "viewer shows .glb or .gltf" in capsys.readouterr().err
    assert not (tmp_path / "b.ply").exists()
    # bake --view bakes, then serves what it wrote
    calls = []
    monkeypatch.setattr(viewer, "serve", lambda path, port=None, open=False: calls.append((path, port, open)) or 0)
    out = str(tmp_path / "b.gltf")
    assert radiosity_cli.main(["bake", "--view", "--port", "8123", "-o", out, "--max-patch-area", "40000", "-q"]) == 0
    assert calls == [(out, 8123, False)]
    valid_gltf(out)


KHRONOS = Path(__file__).resolve().parents[1] / "scene" / "data" / "khronos"


@pytest.mark.parametrize("asset, camera", [("SimpleMeshes.gltf", None), ("Cameras.gltf", 1)])
def test_a_bake_in_the_files_node_hierarchy_shows_every_mesh_from_the_chosen_camera(tmp_path, asset, camera):
    """SimpleMeshes: two nodes that shared one mesh, each baked into a mesh of its own; Cameras:
    the second of the file's cameras (orthographic) chosen, kept as the file's cameras[1]."""
    out = tmp_path / "b.glb"
    radiosity.bake(str(KHRONOS / asset), out, max_patch_area=0.05, preview=tmp_path / "preview.png",
                   preview_size=SIZE, camera=camera)
    doc, _ = radiosity.gltf.read(out)
    assert doc["scenes"][0]["extras"]["warplight"]["camera"] == (camera or 0)
    assert len([n for n in doc["nodes"] if "mesh" in n]) == len(doc["meshes"]) == (2 if camera is None else 1)
    server = viewer.make_server(out)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        url = viewer.url(server, f"ui=0&width={SIZE}&height={SIZE}")
        title, status = page_status(url, tmp_path / "profile")
        assert title == "ready" and not status, (title, status)
        shot = screenshot(url, tmp_path / "profile", tmp_path / "shot.png")
        lifted = screenshot(url + "&mode=radiance&exposure=1", tmp_path / "profile", tmp_path / "lifted.png")
    finally:
        server.shutdown()
        server.server_close()
    preview = np.asarray(Image.open(tmp_path / "preview.png").convert("RGB"), np.float64)
    assert shot.std() > 20, "blank canvas"
    diff = np.abs(shot - preview).mean()
    print(f"{asset}: browser vs preview: mean |difference| {diff:.2f}/255")
    assert diff <= MAX_MEAN_DIFF, diff
    # the radiance of every mesh, one stop up: what a bake at exposure 1 shows
    radiosity.bake(str(KHRONOS / asset), tmp_path / "e1.glb", max_patch_area=0.05, preview=tmp_path / "e1.png",
                   preview_size=SIZE, camera=camera, exposure=1.0)
    e1 = np.asarray(Image.open(tmp_path / "e1.png").convert("RGB"), np.float64)
    assert e1.mean() > preview.mean() + 5 and np.abs(lifted - e1).mean() <= MAX_MEAN_DIFF
    if camera is not None:   # and not the file's first camera's view
        radiosity.bake(str(KHRONOS / asset), tmp_path / "c0.glb", max_patch_area=0.05,
                       preview=tmp_path / "first.png", preview_size=SIZE)
        first = np.asarray(Image.open(tmp_path / "first.png").convert("RGB"), np.float64)
        print(f"{asset}: browser vs the first camera's preview: {np.abs(shot - first).mean():.2f}/255")
        assert np.abs(shot - first).mean() > 2 * diff
