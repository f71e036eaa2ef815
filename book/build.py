"""Build the book: the notebooks executed in full mode on `results/`, and the docs, as one site.

    .venv/bin/python book/build.py [--out book/_build] [--jobs 2] [--force]

1. Every notebook of notebooks/ is copied, given a first cell that installs book/hook.py (Rerun
   recordings become a picture, the .rrd and a link to the offline viewer), run with
   EXPLORE_KIT_QUICK=0 in OUT/run/NAME/ (so its runs/ lands there, not in notebooks/), and
   saved to OUT/src/notebooks/ without that cell. notebooks/ is never written to. A notebook
   whose file, book/hook.py and explore_kit/ are unchanged since its last run is reused.
2. book/index.md, book/conf.py, docs/*.md and every page, picture or file they link to (followed
   from page to page) are copied into OUT/src/ at their place in the repository; a link to a
   folder points to its README.md if it has one, else becomes plain text.
3. Rerun's web viewer (from rerun-notebook), book/viewer.html and the recordings go to the
   site as they are; Sphinx with MyST-NB renders OUT/src/ into OUT/html/.
Nothing is downloaded. Ends with the site's entry page, its size and the wall time.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

BOOK = Path(__file__).resolve().parent
REPO = BOOK.parent
CELL_TIMEOUT_S = 900
LINK = re.compile(r"(!?)\[((?:[^\]\\]|\\.)*)\]\(\s*<?([^)\s>]+)>?((?:\s+\"[^\"]*\")?)\s*\)")
IMG_SRC = re.compile(r"(<img\b[^>]*\bsrc=\")([^\"]+)(\")")
FENCE = re.compile(r"(^```.*?^```)", re.S | re.M)
INLINE_CODE = re.compile(r"`[^`\n]*`")


def say(msg: str) -> None:
    print(msg, flush=True)


# -- 1. the notebooks --------------------------------------------------------------------------

def tree_digest(paths) -> str:
    h = hashlib.sha256()
    for path in paths:
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(str(f.relative_to(REPO)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def execute(notebook: Path, out: Path, extra: Path, kit_digest: str, force: bool) -> tuple[str, float]:
    """Run one notebook in full mode into out/src/notebooks/; returns (what happened, seconds)."""
    import nbformat
    from jupyter_client.manager import KernelManager
    from nbclient import NotebookClient

    target = out / "src" / "notebooks" / notebook.name
    stamp = out / "run" / f"{notebook.stem}.digest"
    digest = hashlib.sha256(notebook.read_bytes() + kit_digest.encode()).hexdigest()
    if not force and target.is_file() and stamp.is_file() and stamp.read_text() == digest:
        return "reused", 0.0
    nb = nbformat.read(notebook, as_version=4)
    hook = nbformat.v4.new_code_cell(
        f"import sys; sys.path.insert(0, {str(BOOK)!r}); import hook; "
        f"hook.install({str(extra / 'recordings')!r}, {notebook.stem[:2]!r})")
    nb.cells.insert(0, hook)
    cwd = out / "run" / notebook.stem
    shutil.rmtree(cwd, ignore_errors=True)
    cwd.mkdir(parents=True)
    # Full mode, in the kernel's environment; the live viewer is off (the hook shows a picture).
    t0 = time.perf_counter()
    # IPC sockets, not TCP ports: kernels started at once cannot pick the same port.
    km = KernelManager(kernel_name="python3", transport="ipc", ip=str(cwd / "kernel"))
    client = NotebookClient(nb, km=km, timeout=CELL_TIMEOUT_S, resources={"metadata": {"path": str(cwd)}})
    try:
        client.execute(env=dict(os.environ, EXPLORE_KIT_QUICK="0", EXPLORE_KIT_NO_VIEWER="1"))
    finally:
        km.shutdown_kernel(now=True)
    seconds = time.perf_counter() - t0
    nb.cells.pop(0)
    target.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, target)
    stamp.write_text(digest)
    return "ran", seconds


# -- 2. the pages and what they link to ---------------------------------------------------------

def staged_path(repo_path: Path) -> Path:
    """Where a repository file sits in the staged sources (book/index.md is the root page)."""
    if repo_path == BOOK / "index.md":
        return Path("index.md")
    return repo_path.relative_to(REPO)


def toc_entries(index: Path) -> set[str]:
    """The documents named in index.md's toctrees (without suffix)."""
    entries = set()
    for block in re.findall(r"^```\{toctree\}\n(.*?)^```", index.read_text(encoding="utf-8"), re.S | re.M):
        entries |= {line.strip() for line in block.splitlines() if line.strip() and not line.startswith(":")}
    return entries


def rewrite_links(text: str, page: Path, pages: list, files: set) -> str:
    """Point the relative links of `page` (a repository file) at their staged places; note the
    pages and files they need in `pages` and `files`. Code (fenced and inline) is left alone."""
    here = staged_path(page).parent

    def target_of(raw: str) -> str | None:
        """The staged link for `raw`, or None for a link to a folder without a README.md."""
        if re.match(r"^[a-z][a-z0-9+.-]*:", raw) or raw.startswith("#"):
            return raw
        path, hash_, anchor = raw.partition("#")
        path = path.split("?")[0]
        resolved = (page.parent / path).resolve()
        if not resolved.is_relative_to(REPO) or not resolved.exists():
            return raw  # tests/test_docs_links.py keeps these out of the docs
        if resolved.is_dir():
            if not (resolved / "README.md").is_file():
                return None
            resolved = resolved / "README.md"
        if resolved.suffix in (".md", ".ipynb"):
            pages.append(resolved)
        else:
            files.add(resolved)
        return os.path.relpath(staged_path(resolved), here) + hash_ + anchor

    def link(m: re.Match, code: list) -> str:
        if any(a < m.start() < b for a, b in code):
            return m.group(0)  # inside inline code: not a link
        bang, label, raw, title = m.groups()
        new = target_of(raw)
        if new is None:
            return label
        return f"{bang}[{label}]({new}{title})"

    def img(m: re.Match) -> str:
        new = target_of(m.group(2))
        return m.group(1) + (new or m.group(2)) + m.group(3)

    parts = FENCE.split(text)
    for i in range(0, len(parts), 2):  # the even parts are outside fenced code
        code = [m.span() for m in INLINE_CODE.finditer(parts[i])]
        parts[i] = IMG_SRC.sub(img, LINK.sub(lambda m: link(m, code), parts[i]))
    return "".join(parts)


def stage_pages(src: Path) -> int:
    """Copy index.md, docs/*.md, and what they link to, into src; returns the number of pages."""
    import nbformat

    in_toc = toc_entries(BOOK / "index.md")
    queue = [BOOK / "index.md", *sorted((REPO / "docs").glob("*.md")),
             *sorted((REPO / "notebooks").glob("*.ipynb"))]
    done, files = set(), set()
    while queue:
        page = queue.pop(0)
        if page in done:
            continue
        done.add(page)
        rel = staged_path(page)
        dest = src / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        if page.suffix == ".ipynb":
            if not dest.is_file():
                raise SystemExit(f"{page.relative_to(REPO)} is linked but is not a notebook of notebooks/.")
            nb = nbformat.read(dest, as_version=4)
            for cell in nb.cells:
                if cell.cell_type == "markdown":
                    cell.source = rewrite_links(cell.source, page, queue, files)
            nbformat.write(nb, dest)
            continue
        text = rewrite_links(page.read_text(encoding="utf-8"), page, queue, files)
        if str(rel.with_suffix("")) not in in_toc and rel != Path("index.md") and not text.startswith("---"):
            text = "---\norphan: true\n---\n\n" + text  # a page reached by links, not in the toc
        dest.write_text(text, encoding="utf-8")
    for f in files:
        (src / staged_path(f)).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(f, src / staged_path(f))
    return len(done)


def stage_viewer(extra: Path) -> None:
    """Rerun's web viewer (the files of the installed rerun-notebook) and the viewer page."""
    import rerun_notebook

    shutil.copytree(Path(rerun_notebook.__file__).parent / "static", extra / "rerun", dirs_exist_ok=True)
    shutil.copy2(BOOK / "viewer.html", extra / "viewer.html")
    (extra / "recordings").mkdir(parents=True, exist_ok=True)
    shutil.copy2(REPO / "results" / "test_map2.rrd", extra / "recordings" / "test_map2.rrd")


# -- 3. the site --------------------------------------------------------------------------------

def size_mb(folder: Path) -> float:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file()) / 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=BOOK / "_build", help="build folder (default book/_build)")
    ap.add_argument("--jobs", type=int, default=2, help="notebooks run at once (default 2)")
    ap.add_argument("--force", action="store_true", help="run every notebook again")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs must be at least 1, got {args.jobs}.")
    t0 = time.perf_counter()
    out = args.out.resolve()
    src, html = out / "src", out / "html"
    extra = src / "_extra"
    # The staged pages are rebuilt each time; executed notebooks and recordings are kept.
    for child in (src.iterdir() if src.is_dir() else []):
        if child.name not in ("notebooks", "_extra"):
            shutil.rmtree(child) if child.is_dir() else child.unlink()
    (src / "notebooks").mkdir(parents=True, exist_ok=True)
    stage_viewer(extra)

    notebooks = sorted((REPO / "notebooks").glob("*.ipynb"))
    kit_digest = tree_digest([REPO / "explore_kit", BOOK / "hook.py"])
    say(f"running {len(notebooks)} notebooks in full mode (EXPLORE_KIT_QUICK=0), {args.jobs} at a time")
    with ProcessPoolExecutor(args.jobs) as pool:
        futures = {nb: pool.submit(execute, nb, out, extra, kit_digest, args.force) for nb in notebooks}
        for nb, fut in futures.items():
            what, seconds = fut.result()
            say(f"  {nb.name}: {what}" + (f" in {seconds:.0f} s" if what == "ran" else ""))

    shutil.copy2(BOOK / "conf.py", src / "conf.py")
    n_pages = stage_pages(src)
    say(f"staged {n_pages} pages in {src}")
    t_sphinx = time.perf_counter()
    # -W: a warning (a link or anchor Sphinx cannot resolve, a bad page) fails the build.
    cmd = [sys.executable, "-m", "sphinx", "-b", "html", "-q", "-W", "--keep-going", "-j", str(args.jobs),
           str(src), str(html)]
    say("$ " + " ".join(cmd))
    if subprocess.run(cmd).returncode != 0:
        raise SystemExit("sphinx-build failed or warned (its messages are above).")
    n_html = len([p for p in html.rglob("*.html") if not p.relative_to(html).parts[0].startswith("_")])
    say(f"sphinx: {time.perf_counter() - t_sphinx:.0f} s")
    say(f"the book: {html / 'index.html'} ({n_html} pages, {size_mb(html):.0f} MB) "
        f"in {time.perf_counter() - t0:.0f} s")
    (out / "build.json").write_text(json.dumps(
        {"seconds": round(time.perf_counter() - t0, 1), "pages": n_html, "size_mb": round(size_mb(html), 1)}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
