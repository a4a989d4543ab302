"""Screenshot a recorded episode in Rerun's web viewer in headless Chromium (docs/rerun_screenshot.png).

    .venv/bin/python scripts/screenshot_rerun.py [--out docs/rerun_screenshot.png] [--terrain rock] [--seed 2]

Steps: record one episode with `python -m offroad_sim.view`; serve it with `rerun --serve-web` (HOME is a
temporary folder, analytics disabled); open the viewer in headless Chromium (Debian's `chromium`,
WebGL through SwiftShader) driven over the DevTools protocol; wait for it to render; capture a PNG.
Needs `apt-get install -y chromium`. Ports 9090 (web viewer), 9876 (gRPC) and 9222 (DevTools) must be free.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
WEB_PORT, GRPC_PORT, DEVTOOLS_PORT = 9090, 9876, 9222
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


def wait_for_http(url: str, timeout: float) -> None:
    """Poll `url` until it answers (or raise TimeoutError after `timeout` seconds)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=2):
                return
        except OSError:
            if time.monotonic() > deadline:
                raise TimeoutError(f"{url} did not answer within {timeout} s") from None
            time.sleep(0.5)


async def capture(page_url: str, out: Path, width: int, height: int, wait: float) -> None:
    """Load `page_url` in the first DevTools tab, wait `wait` seconds, save a PNG screenshot to `out`."""
    import websockets

    with urllib.request.urlopen(f"http://127.0.0.1:{DEVTOOLS_PORT}/json") as response:
        tab = next(t for t in json.load(response) if t["type"] == "page")
    async with websockets.connect(tab["webSocketDebuggerUrl"], max_size=64 * 2**20) as ws:
        counter = 0

        async def call(method: str, **params):
            nonlocal counter
            counter += 1
            await ws.send(json.dumps({"id": counter, "method": method, "params": params}))
            while True:
                message = json.loads(await ws.recv())
                if message.get("id") == counter:
                    return message.get("result", {})

        await call(
            "Emulation.setDeviceMetricsOverride",
            width=width,
            height=height,
            deviceScaleFactor=1,
            mobile=False,
        )
        await call("Page.enable")
        await call("Page.navigate", url=page_url)
        await asyncio.sleep(wait)
        shot = await call("Page.captureScreenshot", format="png")
        out.write_bytes(base64.b64decode(shot["data"]))


def main() -> None:
    parser = argparse.ArgumentParser(
        allow_abbrev=False,
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--out", type=Path, default=REPO / "docs" / "rerun_screenshot.png", help="PNG to write"
    )
    parser.add_argument(
        "--terrain", default="rock", help="terrain preset of the recorded episode (default rock)"
    )
    parser.add_argument(
        "--policy", default="scripted", help="policy that drives (default: the scripted driver)"
    )
    parser.add_argument("--seed", type=int, default=2, help="reset seed of the recorded episode (default 2)")
    parser.add_argument(
        "--size", default="1600x900", help="viewport WIDTHxHEIGHT in pixels (default 1600x900)"
    )
    parser.add_argument(
        "--wait",
        type=float,
        default=45.0,
        help="seconds to let the viewer load and render before the capture (default 45)",
    )
    args = parser.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        sys.exit("error: chromium not found; install it with `apt-get install -y chromium`")
    width, height = (int(v) for v in args.size.split("x"))

    with tempfile.TemporaryDirectory(prefix="rerun-shot-") as tmp:
        tmp = Path(tmp)
        env = {**os.environ, "HOME": str(tmp / "home")}
        (tmp / "home").mkdir()
        rrd = tmp / "episode.rrd"
        subprocess.run(
            [
                sys.executable,
                "-m",
                "offroad_sim.view",
                "--terrain",
                args.terrain,
                "--policy",
                args.policy,
                "--episodes",
                "1",
                "--seed-offset",
                str(args.seed),
                "--rerun",
                str(rrd),
                "--no-progress",
            ],
            cwd=REPO,
            env=env,
            check=True,
        )
        rerun = str(Path(sys.executable).with_name("rerun"))
        subprocess.run([rerun, "analytics", "disable"], env=env, check=True, capture_output=True)
        # own process groups: the `rerun` wrapper and chromium both start children that must go too
        processes = [
            subprocess.Popen(
                [
                    rerun,
                    "--serve-web",
                    "--web-viewer-port",
                    str(WEB_PORT),
                    "--port",
                    str(GRPC_PORT),
                    str(rrd),
                ],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        ]
        try:
            wait_for_http(f"http://127.0.0.1:{WEB_PORT}/", timeout=30)
            processes.append(
                subprocess.Popen(
                    [
                        chromium,
                        *CHROMIUM_FLAGS,
                        f"--user-data-dir={tmp / 'chromium'}",
                        f"--remote-debugging-port={DEVTOOLS_PORT}",
                        f"--window-size={width},{height}",
                        "about:blank",
                    ],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    start_new_session=True,
                )
            )
            wait_for_http(f"http://127.0.0.1:{DEVTOOLS_PORT}/json/version", timeout=30)
            url = f"http://127.0.0.1:{WEB_PORT}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{GRPC_PORT}%2Fproxy&renderer=webgl"
            args.out.parent.mkdir(parents=True, exist_ok=True)
            asyncio.run(capture(url, args.out, width, height, args.wait))
        finally:
            for process in reversed(processes):
                os.killpg(process.pid, signal.SIGTERM)
                process.wait(timeout=10)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
