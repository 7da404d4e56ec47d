"""A real headless browser for the HTML tests: Playwright driving Debian's Chromium
(``/usr/bin/chromium``, installed by ``make system-deps``; Playwright's own browser download is
not used), offline: every request that leaves the file is refused and recorded."""

from __future__ import annotations

import shutil
import tempfile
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


def open_page(path: Path, wait_ms: int = 1500, size=(1000, 800)) -> PageReport:
    """Open ``path`` (a local HTML file) in headless Chromium and report what happened."""
    if not Path(CHROMIUM).exists() or shutil.which("chromium") is None:
        pytest.skip("Chromium is not installed (make system-deps installs it)")
    sync = pytest.importorskip("playwright.sync_api")
    import numpy as np
    from PIL import Image

    out = PageReport()
    profile = tempfile.mkdtemp(prefix="nlpik-chromium-")
    with sync.sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            profile,
            executable_path=CHROMIUM,
            headless=True,
            args=ARGS,  # the fresh profile folder is the --user-data-dir
            viewport={"width": size[0], "height": size[1]},
        )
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
                import io

                out.canvas = np.asarray(Image.open(io.BytesIO(canvas.screenshot())).convert("RGB"))
        finally:
            ctx.close()
    shutil.rmtree(profile, ignore_errors=True)
    return out
