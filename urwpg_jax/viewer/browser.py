"""Headless Chromium for the viewer's tests and ``urwpg bench --viewer``: Playwright driving the system one.

Playwright's own browser download does not work offline; this drives an installed Chromium instead (Debian:
``apt-get install chromium``; another one with ``URWPG_CHROMIUM=/path/to/chrome``). :func:`unavailable` says
why the browser cannot run here (for a clear pytest skip), or None.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

# Flags that keep Chromium quiet on a machine without a network or a display (a fresh profile each launch is
# Playwright's default).
CHROMIUM_FLAGS: tuple[str, ...] = (
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--force-device-scale-factor=1",
)
CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")


def chromium_path() -> str | None:
    """``$URWPG_CHROMIUM``, else the first Chromium on PATH (or /usr/bin/chromium), else None."""
    env = os.environ.get("URWPG_CHROMIUM")
    if env:
        return env if Path(env).exists() else None
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return "/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None


def unavailable() -> str | None:
    """Why the viewer cannot be opened in a browser here, or None when it can."""
    if importlib.util.find_spec("playwright") is None:
        return "the Python package 'playwright' is not installed (pip install -e '.[dev]')"
    if chromium_path() is None:
        return ("no Chromium found (Debian: apt-get install chromium; or set URWPG_CHROMIUM to a Chrome or "
                "Chromium binary)")
    return None


@contextlib.contextmanager
def chromium() -> Iterator[Any]:
    """A headless Chromium (Playwright ``Browser``), closed on exit."""
    reason = unavailable()
    if reason:
        raise RuntimeError(f"cannot start a browser: {reason}")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium_path(), headless=True,
                                     args=list(CHROMIUM_FLAGS))
        try:
            yield browser
        finally:
            browser.close()


class Page:
    """One viewer page: the Playwright page plus what it logged and what it asked the network for.

    Attributes: page: the Playwright ``Page``. console: (type, text) of every console message and page error.
      requests: URLs of every request after the page itself (a self-contained page makes none).
    """

    def __init__(self, page: Any) -> None:
        self.page = page
        self.console: list[tuple[str, str]] = []
        self.requests: list[str] = []

    @property
    def errors(self) -> list[str]:
        """Console errors and warnings, and uncaught exceptions."""
        return [f"{k}: {t}" for k, t in self.console if k in ("error", "warning", "pageerror")]


def open_viewer(browser: Any, html: str | os.PathLike[str], width: int = 1280, height: int = 800,
                timeout_ms: int = 60_000) -> Page:
    """Open a viewer page from a file and wait until it has drawn its first frame."""
    url = Path(html).resolve().as_uri()
    page = browser.new_page(viewport={"width": width, "height": height}, device_scale_factor=1)
    out = Page(page)
    page.on("console", lambda m: out.console.append((m.type, m.text)))
    page.on("pageerror", lambda e: out.console.append(("pageerror", str(e))))
    page.on("request", lambda r: out.requests.append(r.url) if r.url != url else None)
    page.goto(url, wait_until="load", timeout=timeout_ms)
    page.wait_for_function("window.urwpg && window.urwpg.ready === true", timeout=timeout_ms)
    # the page fits the field to the window again once its fonts are in: wait for that frame
    page.evaluate("document.fonts.ready.then(() => new Promise(r => requestAnimationFrame(() => "
                  "requestAnimationFrame(r))))")
    return out
