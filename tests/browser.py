"""A headless Chromium driven over the DevTools protocol (no Selenium, no Playwright): open a
page, wait for its text, read it, screenshot it. Test helper for tests/test_app_browser.py."""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--hide-scrollbars",
    "--no-first-run",
    "--no-default-browser-check",
    "--mute-audio",
)


def find_chromium() -> str | None:
    """A Chromium binary on the PATH (``$CHROMIUM`` first), or None."""
    names = [os.environ["CHROMIUM"]] if os.environ.get("CHROMIUM") else []
    for name in [*names, *CHROMIUM_NAMES]:
        found = shutil.which(name)
        if found:
            return found
    return None


class Browser:
    """One headless Chromium with one page; ``with Browser(binary, (w, h)) as b: ...``."""

    def __init__(self, binary: str, size: tuple[int, int] = (1400, 900), timeout: float = 60.0):
        from websockets.sync.client import connect

        self._profile = tempfile.mkdtemp(prefix="graspxl-chromium-")
        self._proc = subprocess.Popen(
            [
                binary,
                *FLAGS,
                f"--window-size={size[0]},{size[1]}",
                "--remote-debugging-port=0",
                f"--user-data-dir={self._profile}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        port_file = os.path.join(self._profile, "DevToolsActivePort")
        deadline = time.monotonic() + timeout
        while not os.path.exists(port_file) or not open(port_file).read().strip():
            if time.monotonic() > deadline or self._proc.poll() is not None:
                self.close()
                raise RuntimeError("chromium did not start its DevTools endpoint")
            time.sleep(0.1)
        port = int(open(port_file).read().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list") as r:
            pages = [p for p in json.load(r) if p.get("type") == "page"]
        self._ws = connect(pages[0]["webSocketDebuggerUrl"], max_size=None, open_timeout=timeout)
        self._id = 0
        self.timeout = timeout

    def call(self, method: str, **params) -> dict:
        """One DevTools command; returns its result (events are skipped)."""
        self._id += 1
        self._ws.send(json.dumps({"id": self._id, "method": method, "params": params}))
        while True:
            msg = json.loads(self._ws.recv(timeout=self.timeout))
            if msg.get("id") == self._id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

    def open(self, url: str) -> None:
        self.call("Page.enable")
        self.call("Page.navigate", url=url)

    def text(self) -> str:
        """The page's visible text (``document.body.innerText``)."""
        r = self.call("Runtime.evaluate", expression="document.body ? document.body.innerText : ''")
        return r.get("result", {}).get("value", "")

    def wait_for_text(self, *needles: str, timeout: float = 60.0) -> str:
        """Wait until the page's text holds every needle; returns the text.

        Raises:
          TimeoutError: with the text it had.
        """
        deadline = time.monotonic() + timeout
        while True:
            text = self.text()
            if all(n in text for n in needles):
                return text
            if time.monotonic() > deadline:
                raise TimeoutError(f"page text lacks {needles}: {text[-2000:]!r}")
            time.sleep(0.5)

    def wait_idle_scene(self, timeout: float = 60.0, every: float = 2.0) -> None:
        """Wait until two screenshots ``every`` seconds apart are the same (meshes loaded,
        fades done), or ``timeout``."""
        deadline, last = time.monotonic() + timeout, None
        while time.monotonic() < deadline:
            time.sleep(every)
            shot = self.call("Page.captureScreenshot", format="png")["data"]
            if shot == last:
                return
            last = shot

    def screenshot(self, path: str) -> str:
        """Save a PNG of the viewport."""
        data = self.call("Page.captureScreenshot", format="png")["data"]
        with open(path, "wb") as f:
            f.write(base64.b64decode(data))
        return path

    def close(self) -> None:
        if getattr(self, "_ws", None) is not None:
            self._ws.close()
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
