"""The served web viewer, opened in headless Chromium, renders a recording sent by `Viewer`.

Slow (the viewer's application bundle loads in software WebGL: 30-60 s) and only where
Debian's ``chromium`` is installed; run with ``pytest -m slow tests/view``.
"""

from __future__ import annotations

import asyncio
import base64
import io
import json
import shutil
import socket
import subprocess
import time
import urllib.parse
import urllib.request
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun")
websockets = pytest.importorskip("websockets")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(shutil.which("chromium") is None, reason="needs Debian's chromium"),
]

MAGENTA = (255, 0, 255)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _screenshots(debug_port: int, url: str, seconds: float) -> list[np.ndarray]:
    """Screenshots of ``url`` every 5 s for ``seconds``, as uint8 (H, W, 3)."""
    from PIL import Image

    with urllib.request.urlopen(f"http://127.0.0.1:{debug_port}/json", timeout=10) as r:
        page = next(p for p in json.loads(r.read()) if p["type"] == "page")
    shots: list[np.ndarray] = []
    async with websockets.connect(page["webSocketDebuggerUrl"], max_size=2**26) as ws:
        key = 0

        async def call(method: str, **params: object) -> dict:
            nonlocal key
            key += 1
            await ws.send(json.dumps({"id": key, "method": method, "params": params}))
            while True:
                reply = json.loads(await ws.recv())
                if reply.get("id") == key:
                    return reply.get("result", {})

        await call("Page.navigate", url=url)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            await asyncio.sleep(5.0)
            data = (await call("Page.captureScreenshot", format="png"))["data"]
            image = Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB")
            shots.append(np.asarray(image))
            if _magenta(shots[-1]) > 2000:
                break
    return shots


def _magenta(image: np.ndarray) -> int:
    return int(np.all(np.abs(image.astype(int) - MAGENTA) < 40, axis=-1).sum())


def test_the_web_viewer_page_renders_the_camera_frame(tmp_path: Path) -> None:
    from vlmpc.types import ActionSpace, Observation, Task
    from vlmpc.view.logger import RerunStepLogger
    from vlmpc.view.target import ViewTarget
    from vlmpc.view.viewer import Viewer

    viewer = Viewer(ViewTarget("web"), echo=None, web_port=_free_port(), grpc_port=_free_port())
    frame = np.zeros((64, 64, 3), np.uint8)
    frame[:] = MAGENTA  # a colour the viewer's own interface never shows
    space = ActionSpace(("dx", "dy"), (-1.0, -1.0), (1.0, 1.0), translation=(0, 1))
    logger = RerunStepLogger(viewer.open("web-test"), space)
    logger.on_reset(Observation(frame), Task("reach", "go"))
    viewer.close()
    assert viewer.url is not None
    page = f"{viewer.page}/?url={urllib.parse.quote(viewer.url, safe='')}"
    debug = _free_port()
    browser = subprocess.Popen(
        ["chromium", "--headless=new", "--no-sandbox", "--use-gl=angle",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--window-size=1280,800",
         f"--remote-debugging-port={debug}", f"--user-data-dir={tmp_path / 'chromium'}",
         "about:blank"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        time.sleep(3.0)
        shots = asyncio.run(_screenshots(debug, page, 120.0))
    finally:
        browser.terminate()
        browser.wait(timeout=30)
    assert shots and _magenta(shots[-1]) > 2000, "the camera view never showed the frame"
