"""A real headless browser for the HTML tests: Playwright driving Debian's Chromium
(``/usr/bin/chromium``, installed by ``make system-deps``; Playwright's own browser download is
not used), offline: every request that leaves the file is refused and recorded.  A test module
launches one browser (:func:`chromium`, about 0.6 s) and opens each page in a fresh context of it
(about 0.8 s) instead of a browser per page (about 1.6 s)."""

from __future__ import annotations

import shutil
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


@dataclass
class PageReport:
    """What opening a page showed: console errors, page errors, requests that left the file,
    images (src, natural width), and a screenshot of the page's first canvas (or None)."""

    console_errors: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)
    network: list[str] = field(default_factory=list)
    images: list[tuple[str, int]] = field(default_factory=list)
    canvas: object = None


@contextmanager
def chromium():
    """One headless Chromium for a module's pages (:func:`open_page` gives each page a fresh,
    isolated context: no cookies, cache or storage carried from one page to the next)."""
    if not Path(CHROMIUM).exists() or shutil.which("chromium") is None:
        pytest.skip("Chromium is not installed (make system-deps installs it)")
    sync = pytest.importorskip("playwright.sync_api")
    with sync.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=ARGS)
        try:
            yield browser
        finally:
            browser.close()


def open_page(browser, path: Path, wait_ms: int = 1500, size=(1000, 800)) -> PageReport:
    """Open ``path`` (a local HTML file) in a new context of ``browser`` and report what
    happened."""
    import io

    import numpy as np
    from PIL import Image

    out = PageReport()
    ctx = browser.new_context(viewport={"width": size[0], "height": size[1]})
    try:
        page = ctx.new_page()
        page.on("console", lambda m: m.type == "error" and out.console_errors.append(m.text))
        page.on("pageerror", lambda e: out.page_errors.append(str(e)))

        def route(r):
            url = r.request.url
            if url.startswith(("file:", "data:", "blob:", "about:")):
                return r.continue_()
            out.network.append(url)
            return r.abort()

        page.route("**/*", route)
        page.goto(Path(path).resolve().as_uri(), wait_until="load")
        page.wait_for_timeout(wait_ms)
        out.images = [
            (img["src"][:80], img["w"])
            for img in page.eval_on_selector_all(
                "img", "els => els.map(e => ({src: e.src, w: e.complete ? e.naturalWidth : 0}))"
            )
        ]
        canvas = page.query_selector("canvas")
        if canvas is not None:
            out.canvas = np.asarray(Image.open(io.BytesIO(canvas.screenshot())).convert("RGB"))
    finally:
        ctx.close()
    return out
