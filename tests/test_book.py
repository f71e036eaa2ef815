"""The built book (`make book`, book/_build/html) in headless Chromium, offline.

Every HTML page of the site is served from 127.0.0.1 and loaded: no page error or console
error, no request to another host (each one is aborted and counted), every local link, image,
stylesheet and script names a file of the site, every link's #anchor is an id of its page, and
every image has drawn (naturalWidth > 0). The viewer page must draw the reference recording.
A planted site with a broken link, image, anchor and an external script shows the check fails.

The browser tests run by `make book-test` only (EXPLORE_KIT_BOOK_TEST=1; `make test` skips
them): they need the built book, Debian's chromium and Playwright (no browser download), and
fail without them. How book/build.py rewrites the docs' links is checked in `make test` too.
"""

from __future__ import annotations

import functools
import io
import http.server
import os
import shutil
import threading
from pathlib import Path
from urllib.parse import parse_qs, unquote, urljoin, urlparse

import pytest

ROOT = Path(__file__).resolve().parents[1]
SITE = ROOT / "book" / "_build" / "html"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]

browser = pytest.mark.skipif(os.environ.get("EXPLORE_KIT_BOOK_TEST") != "1",
                             reason="the book's browser test: run by `make book-test`")


def load_build():
    """book/build.py as a module (book/ is not a package)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("book_build", ROOT / "book" / "build.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module

# Everything a page points at, from the live DOM.
TARGETS_JS = """() => ({
    links: [...document.querySelectorAll('a[href]')].map(a => a.href),
    resources: [...document.querySelectorAll('link[href], script[src], source[src], iframe[src]')]
        .map(e => e.href || e.src),
    images: [...document.images].map(i => ({src: i.currentSrc || i.src, ok: i.complete && i.naturalWidth > 0})),
    ids: [...document.querySelectorAll('[id]')].map(e => e.id)
        .concat([...document.querySelectorAll('a[name]')].map(e => e.name)),
})"""


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@functools.cache
def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    assert path, "Chromium is not installed: apt-get install -y chromium (CI's .ci/run does it)."
    return path


def site_pages(root: Path) -> list[str]:
    """The site's HTML pages (relative paths), without Sphinx's asset folders."""
    return sorted(str(p.relative_to(root)) for p in root.rglob("*.html")
                  if not p.relative_to(root).parts[0].startswith("_"))


def local_file(root: Path, base: str, url: str) -> Path | None:
    """The file of the site `url` names, or None for another host."""
    u = urlparse(url)
    if f"{u.scheme}://{u.netloc}/" != base:
        return None
    path = root / unquote(u.path).lstrip("/")
    return path / "index.html" if path.is_dir() else path


def check_site(root: Path, pages: list[str] | None = None) -> tuple[list[str], list[str]]:
    """Load every page of `root` in Chromium; returns (problems, external links)."""
    from playwright.sync_api import sync_playwright

    pages = site_pages(root) if pages is None else pages
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(QuietHandler, directory=str(root)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{server.server_address[1]}/"
    problems, external, anchors, ids = [], set(), [], {}
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium(), args=CHROMIUM_ARGS)
            page = browser.new_page()
            current = {"name": ""}

            def route(r):
                if local_file(root, base, r.request.url) is None and not r.request.url.startswith("data:"):
                    problems.append(f"{current['name']}: asks the network for {r.request.url}")
                    return r.abort()
                return r.continue_()

            page.route("**/*", route)
            page.on("console", lambda m: m.type == "error" and problems.append(
                f"{current['name']}: console error: {m.text}"))
            page.on("pageerror", lambda e: problems.append(f"{current['name']}: page error: {e}"))
            page.on("response", lambda r: r.status >= 400 and problems.append(
                f"{current['name']}: {r.status} for {r.url}"))
            for name in pages:
                current["name"] = name
                page.goto(base + name, wait_until="load")
                page.wait_for_load_state("networkidle")
                found = page.evaluate(TARGETS_JS)
                ids[name] = set(found["ids"])
                for url in found["links"] + found["resources"]:
                    u = urlparse(url)
                    if u.scheme in ("mailto", "data", "javascript"):
                        continue
                    file = local_file(root, base, url)
                    if file is None:
                        external.add(url)
                        continue
                    if not file.is_file():
                        problems.append(f"{name}: broken link {url} (no file {file.relative_to(root)})")
                        continue
                    if file.suffix == ".html" and u.fragment:
                        anchors.append((name, url, str(file.relative_to(root)), unquote(u.fragment)))
                    rrd = parse_qs(u.query).get("rrd")
                    if file.name == "viewer.html" and rrd and not (file.parent / rrd[0]).is_file():
                        problems.append(f"{name}: the viewer link {url} names no recording")
                for img in found["images"]:
                    if not img["ok"]:
                        problems.append(f"{name}: image {img['src']} did not load")
            for name, url, target, fragment in anchors:
                if target not in ids:
                    current["name"] = target
                    page.goto(base + target, wait_until="load")
                    ids[target] = set(page.evaluate(TARGETS_JS)["ids"])
                if fragment not in ids[target]:
                    problems.append(f"{name}: broken anchor {url}")
            browser.close()
    finally:
        server.shutdown()
        server.server_close()
    return problems, sorted(external)


# -- the checker can fail ---------------------------------------------------------------------

PNG_1PX = bytes.fromhex("89504e470d0a1a0a0000000d4948445200000001000000010806000000"
                        "1f15c4890000000d49444154789c6360000002000154a24f5d0000000049454e44ae426082")


def planted_site(tmp: Path, broken: bool) -> Path:
    (tmp / "ok.png").write_bytes(PNG_1PX)
    (tmp / "page.html").write_text('<html><body><h1 id="there">there</h1></body></html>')
    bad = ('<a href="missing.html">x</a><img src="gone.png"><a href="page.html#nowhere">y</a>'
           '<script src="https://cdn.example.invalid/x.js"></script>') if broken else ""
    (tmp / "index.html").write_text(
        '<html><body><a href="page.html#there">ok</a><img src="ok.png">'
        f'<a href="https://example.org/">a web address</a>{bad}</body></html>')
    return tmp


@browser
def test_the_check_passes_a_sound_site(tmp_path):
    problems, external = check_site(planted_site(tmp_path, broken=False))
    assert problems == []
    assert external == ["https://example.org/"]


@browser
def test_the_check_finds_a_broken_link_image_anchor_and_a_network_request(tmp_path):
    problems, _ = check_site(planted_site(tmp_path, broken=True), pages=["index.html"])
    text = "\n".join(problems)
    assert "broken link" in text and "missing.html" in text, text
    assert "gone.png did not load" in text, text
    assert "broken anchor" in text and "#nowhere" in text, text
    assert "asks the network for https://cdn.example.invalid/x.js" in text, text


# -- the book -----------------------------------------------------------------------------------

def test_links_are_pointed_at_the_staged_site():
    build = load_build()
    pages, files = [], set()
    text = ("[table](../results/compare.md), [code](../explore_kit/), [runs](../results/trained_in_pybullet/), "
            "![pic](robot_exploring.png), [web](https://example.org/), [here](#the-book), [`results/`](../results/), "
            "`[not a link](../explore_kit/)`\n```\n[fenced](../explore_kit/)\n```\n")
    out = build.rewrite_links(text, ROOT / "docs" / "notebooks.md", pages, files)
    assert "[table](../results/compare.md)" in out
    assert "[code]" not in out and ", code, " in out          # a folder without a README.md: plain text
    assert "[runs](../results/trained_in_pybullet/README.md)" in out
    assert ", `results/`, " in out                            # a label in backticks is not code
    assert "![pic](robot_exploring.png)" in out and "[web](https://example.org/)" in out and "[here](#the-book)" in out
    assert "`[not a link](../explore_kit/)`" in out and "[fenced](../explore_kit/)" in out   # code is left alone
    assert pages == [ROOT / "results" / "compare.md", ROOT / "results" / "trained_in_pybullet" / "README.md"]
    assert files == {ROOT / "docs" / "robot_exploring.png"}
    # book/index.md is the site's root page: its links are made relative to the root.
    assert build.rewrite_links("![p](../docs/robot_exploring.png)", ROOT / "book" / "index.md", [], set()) \
        == "![p](docs/robot_exploring.png)"


@browser
def test_the_toc_lists_every_notebook_and_doc_page():
    toc = load_build().toc_entries(ROOT / "book" / "index.md")
    wanted = {f"notebooks/{nb.stem}" for nb in (ROOT / "notebooks").glob("*.ipynb")}
    wanted |= {f"docs/{md.stem}" for md in (ROOT / "docs").glob("*.md")}
    assert wanted - toc == set(), f"not in book/index.md's table of contents: {sorted(wanted - toc)}"


@pytest.fixture(scope="module")
def site() -> Path:
    assert (SITE / "index.html").is_file(), f"The book is not built: run `make book` first (no {SITE / 'index.html'})."
    return SITE


@browser
def test_every_notebook_and_doc_page_is_in_the_book(site):
    pages = set(site_pages(site))
    wanted = {f"notebooks/{nb.stem}.html" for nb in (ROOT / "notebooks").glob("*.ipynb")}
    wanted |= {f"docs/{md.stem}.html" for md in (ROOT / "docs").glob("*.md")}
    assert wanted - pages == set(), f"missing from the book: {sorted(wanted - pages)}"
    # Executed in full mode: the notebooks say which mode they ran in.
    assert "quick mode: False" in (site / "notebooks" / "00_quickstart.html").read_text(encoding="utf-8")


@browser
def test_every_page_loads_offline_with_no_broken_link_or_image(site):
    problems, external = check_site(site)
    assert problems == [], f"{len(problems)} problems:\n" + "\n".join(problems[:50])
    print(f"{len(site_pages(site))} pages; {len(external)} links to the web (not followed)")


@browser
def test_the_viewer_page_draws_the_reference_recording(site):
    from playwright.sync_api import sync_playwright
    from PIL import Image

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(QuietHandler, directory=str(site)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{server.server_address[1]}/"
    problems = []
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium(), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1200, "height": 800})
            page.route("**/*", lambda r: r.continue_() if r.request.url.startswith((base, "data:", "blob:"))
                       else (problems.append(f"asks the network for {r.request.url}"), r.abort()))
            page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
            page.on("console", lambda m: m.type == "error" and problems.append(f"console error: {m.text}"))
            page.goto(base + "viewer.html?rrd=recordings/test_map2.rrd")
            page.wait_for_function("() => { const c = document.querySelector('#viewer canvas');"
                                   " return c && c.width > 100 && c.height > 100; }", timeout=120_000)
            page.wait_for_timeout(10_000)  # the Wasm starts and the recording streams in
            box = page.evaluate("() => { const r = document.querySelector('#viewer canvas').getBoundingClientRect();"
                                " return {x: r.x, y: r.y, width: r.width, height: r.height}; }")
            shot = Image.open(io.BytesIO(page.screenshot(clip=box, timeout=90_000)))
            browser.close()
    finally:
        server.shutdown()
        server.server_close()
    assert problems == [], problems
    # The maps' walls are black: a few % of the canvas (an empty or failed viewer has 0.2 %).
    grey = shot.convert("L").histogram()
    dark = sum(grey[:60]) / sum(grey)
    assert dark > 0.02, f"the viewer's canvas shows no map ({dark:.1%} dark pixels)"
