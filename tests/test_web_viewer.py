"""The web viewer, served on localhost for a finished run, loads in headless Chromium.

Chromium is Debian's (tools/setup-system installs it); Playwright drives it with no
browser download. A screenshot is saved to runs/artifacts/web-viewer.png.
"""

import contextlib
import os
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest
from helpers import hilrig_argv

from hilrig.paths import PROJECT_DIR

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARTIFACT = PROJECT_DIR / "runs" / "artifacts" / "web-viewer.png"
DATA_ARRIVED = "re_sorbet::migrations"
LOCAL = "http://127.0.0.1:"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_for_port(port: int, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the viewer server exited"
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
            return
        except OSError:
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=0.2)  # returns early only if the server died
    raise AssertionError(f"nothing listens on port {port}")


@pytest.fixture
def chromium():
    if not Path(CHROMIUM).exists():
        msg = "Debian's chromium is not installed (tools/setup-system installs it)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    return CHROMIUM


def test_web_viewer_serves_the_run_and_loads_without_errors(recorded_run, chromium):
    from playwright.sync_api import sync_playwright

    web, grpc = free_port(), free_port()
    server = subprocess.Popen(
        hilrig_argv("view", str(recorded_run), "--viewer", "web", "--web-port", str(web), "--grpc-port", str(grpc)),
        stdout=subprocess.PIPE,
        text=True,
    )
    errors: list[str] = []
    try:
        wait_for_port(web, server)
        wait_for_port(grpc, server)
        url = f"http://127.0.0.1:{web}/?url=rerun%2Bhttp://127.0.0.1:{grpc}/proxy"
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=chromium,
                headless=True,
                args=[
                    "--no-sandbox",
                    "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader",
                    "--disable-quic",
                    "--no-first-run",
                    "--disable-background-networking",
                    "--disable-component-update",
                    "--disable-sync",
                ],
            )
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            # This machine has no route to the internet. The viewer's own calls out (version
            # check, analytics, examples) are answered here with an empty 204 so that they do
            # not fail; everything the test is about is served from 127.0.0.1.
            page.route(
                "**/*",
                lambda route: (
                    route.continue_() if route.request.url.startswith(LOCAL) else route.fulfill(status=204, body="")
                ),
            )
            console: list[str] = []
            page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
            page.on("console", lambda m: (console.append(m.text), m.type == "error" and errors.append(m.text)))
            response = page.goto(url, wait_until="load")
            assert response is not None and response.status == 200
            page.wait_for_selector("canvas", timeout=120_000)
            # The viewer logs its schema migration as the recording's data arrives over gRPC.
            if not any(DATA_ARRIVED in t for t in console):
                page.wait_for_event("console", predicate=lambda m: DATA_ARRIVED in m.text, timeout=120_000)
            page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
            ARTIFACT.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(ARTIFACT))
            browser.close()
    finally:
        server.terminate()
        server.wait(timeout=30)
    assert errors == []
    assert ARTIFACT.stat().st_size > 50_000, "the screenshot is blank"
