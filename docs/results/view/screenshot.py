"""A headless Chromium screenshot of the Rerun web viewer showing a recording.

Serve the recording first (`rerun --serve-web --web-viewer-port 9090 --port 9877 FILE.rrd`),
then::

    python docs/results/view/screenshot.py OUT.png [SECONDS] [BACK]

Chromium (Debian's ``chromium``) runs headless with SwiftShader's software WebGL and is driven
over the DevTools protocol (``websockets``): open the viewer, wait SECONDS (default 40) for the
application bundle and the recording to load, press the left arrow BACK times (default 1: from
the final observation back to the last planned step), capture the page.
"""

from __future__ import annotations

import asyncio
import base64
import json
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import websockets

VIEWER = "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A9877%2Fproxy"
PORT = 9333


async def capture(out: Path, seconds: float, back: int) -> None:
    with urllib.request.urlopen(f"http://127.0.0.1:{PORT}/json") as response:
        pages = [p for p in json.loads(response.read()) if p["type"] == "page"]
    async with websockets.connect(pages[0]["webSocketDebuggerUrl"], max_size=2**26) as ws:
        ids = iter(range(1, 1000))

        async def call(method: str, **params: object) -> dict:
            key = next(ids)
            await ws.send(json.dumps({"id": key, "method": method, "params": params}))
            while True:
                reply = json.loads(await ws.recv())
                if reply.get("id") == key:
                    return reply.get("result", {})

        await call("Page.enable")
        await call("Page.navigate", url=VIEWER)
        await asyncio.sleep(seconds)
        for _ in range(back):  # the viewer's key for "previous time"
            for kind in ("rawKeyDown", "keyUp"):
                await call(
                    "Input.dispatchKeyEvent",
                    type=kind,
                    key="ArrowLeft",
                    code="ArrowLeft",
                    windowsVirtualKeyCode=37,
                )
            await asyncio.sleep(1.0)
        await asyncio.sleep(2.0)
        shot = await call("Page.captureScreenshot", format="png")
        out.write_bytes(base64.b64decode(shot["data"]))


def main() -> None:
    out = Path(sys.argv[1])
    seconds = float(sys.argv[2]) if len(sys.argv) > 2 else 40.0
    back = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    browser = subprocess.Popen(
        [
            "chromium",
            "--headless=new",
            "--no-sandbox",
            "--use-gl=angle",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--window-size=1600,900",
            f"--remote-debugging-port={PORT}",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        time.sleep(3.0)
        asyncio.run(capture(out, seconds, back))
    finally:
        browser.terminate()
        browser.wait()
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
