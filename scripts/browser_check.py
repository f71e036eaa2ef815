"""Run notebooks in JupyterLab in a real (headless) browser, offline, and check the Rerun viewer.

For each notebook: open it in JupyterLab, Run -> Run All Cells (the menu), wait until every code
cell has run and the kernel is idle, save, then check
- every code cell ran (an execution count on each; Run All stops at the first error),
- no output is an error (from the saved notebook) and no output shows a "Traceback",
- the Rerun notebook viewer's canvas is there, has a size, and is not one flat colour,
and take screenshots (the whole page at the viewer, and the viewer alone) into --shots.

The notebooks are copied to a scratch folder first (JupyterLab saves outputs into the files it
runs), and JupyterLab serves that folder. Every request from the page to a host other than
127.0.0.1 / localhost is aborted and counted: the run is offline.

Needs Debian's chromium (/usr/bin/chromium) and `pip install playwright` (no `playwright install`).

    .venv/bin/python scripts/browser_check.py notebooks/00_quickstart.ipynb ... [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from urllib.parse import urlparse

from playwright.sync_api import sync_playwright

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
LOCAL_HOSTS = {"127.0.0.1", "localhost", "[::1]", "::1"}
REPO = Path(__file__).resolve().parent.parent


def start_lab(root: Path, port: int, token: str, quick: bool, log: Path) -> subprocess.Popen:
    # Own user settings: every cell in the page (no windowing), so outputs, widgets included, render.
    settings = root / ".lab_settings"
    (settings / "@jupyterlab" / "notebook-extension").mkdir(parents=True, exist_ok=True)
    (settings / "@jupyterlab" / "notebook-extension" / "tracker.jupyterlab-settings").write_text(
        json.dumps({"windowingMode": "none"}))
    env = dict(os.environ, RERUN_NOTEBOOK_ASSET="serve-local", JUPYTERLAB_SETTINGS_DIR=str(settings),
               JUPYTERLAB_WORKSPACES_DIR=str(root / ".lab_workspaces"))
    if quick:
        env["EXPLORE_KIT_QUICK"] = "1"
    cmd = [str(Path(sys.executable).parent / "jupyter"), "lab", "--no-browser", "--ip", "127.0.0.1",
           "--port", str(port), "--allow-root", f"--ServerApp.token={token}", f"--ServerApp.root_dir={root}",
           "--LabApp.news_url=", "--LabApp.expose_app_in_browser=True", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"]
    print("$", " ".join(f"{k}={env[k]}" for k in ("RERUN_NOTEBOOK_ASSET", "EXPLORE_KIT_QUICK") if k in env),
          " ".join(cmd), f"(cwd {root})", flush=True)
    proc = subprocess.Popen(cmd, cwd=root, env=env, stdout=log.open("w"), stderr=subprocess.STDOUT)
    for _ in range(120):
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/api/status?token={token}", timeout=2)
            return proc
        except OSError:
            if proc.poll() is not None:
                raise RuntimeError(f"jupyter lab exited: see {log}")
            time.sleep(1)
    raise RuntimeError(f"jupyter lab did not answer: see {log}")


def run_notebook(page, base: str, token: str, name: str, root: Path, shots: Path, timeout_s: float) -> dict:
    result = {"notebook": name}
    page.goto(f"{base}/lab/tree/{name}?token={token}")
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=120_000)
    # Wait until this notebook is the current tab and its kernel is up and idle before Run All.
    page.wait_for_function("""(name) => {
        const w = window.jupyterapp && window.jupyterapp.shell.currentWidget;
        const ctx = w && w.context && w.context.path === name && w.sessionContext;
        return !!(ctx && ctx.session && ctx.session.kernel && ctx.session.kernel.status === 'idle');
    }""", arg=name, timeout=180_000, polling=500)
    time.sleep(2)
    n_code = page.locator(".jp-Notebook .jp-CodeCell").count()
    t0 = time.perf_counter()
    page.locator(".lm-MenuBar-itemLabel", has_text="Run").first.click()
    page.locator(".lm-Menu-item:visible .lm-Menu-itemLabel", has_text="Run All Cells").first.click()
    # Done when no cell is running or queued and the kernel is idle, for 5 s in a row.
    state_js = """() => {
        const w = window.jupyterapp.shell.currentWidget;
        const cells = [...w.content.widgets].filter(c => c.model.type === 'code');
        const running = cells.filter(c => c.model.executionState === 'running'
                                         || (c.promptNode && c.promptNode.textContent.includes('*'))).length;
        const kernel = w.sessionContext.session && w.sessionContext.session.kernel;
        const ran = cells.filter(c => c.model.executionCount !== null).length;
        return {running, ran, cells: cells.length, kernel: kernel ? kernel.status : 'none'};
    }"""
    stable_since = None
    deadline = t0 + timeout_s
    last_print = 0.0
    while time.perf_counter() < deadline:
        st = page.evaluate(state_js)
        if time.perf_counter() - last_print > 30:
            print(f"  {time.perf_counter() - t0:6.0f}s {st}", flush=True)
            last_print = time.perf_counter()
        if st["running"] or st["kernel"] != "idle":
            stable_since = None
        elif stable_since is None:
            stable_since = time.perf_counter()
        elif time.perf_counter() - stable_since >= 5:
            break
        time.sleep(1)
    else:
        result["timed_out"] = True
    result["seconds"] = round((stable_since or time.perf_counter()) - t0, 1)   # Run All -> idle
    page.evaluate("() => window.jupyterapp.shell.currentWidget.context.save()")

    # From the saved copy: execution counts and error outputs.
    nb = json.loads((root / name).read_text())
    code = [(i, c) for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code"]
    not_run = [i for i, c in code if c.get("execution_count") is None]
    errors = [{"cell": i, "execution_count": c.get("execution_count"),
               "error": f"{o.get('ename')}: {o.get('evalue')}", "source": "".join(c["source"])[:200]}
              for i, c in code for o in c.get("outputs", []) if o.get("output_type") == "error"]
    result.update(code_cells=len(code), code_cells_in_page=n_code, not_run=not_run, errors=errors,
                  ran_top_to_bottom=not not_run and not errors and not result.get("timed_out"))
    result["traceback_in_page"] = page.locator(".jp-OutputArea-output", has_text="Traceback").count()

    # The Rerun viewer: a canvas in an output area (the rerun-notebook anywidget).
    canvases = page.locator(".jp-OutputArea-output canvas")
    result["viewer_canvases"] = canvases.count()
    viewer = []
    for k in range(canvases.count()):
        cv = canvases.nth(k)
        cv.scroll_into_view_if_needed()
        time.sleep(8)   # let the viewer load its wasm and draw
        box = cv.bounding_box() or {}
        shot = shots / f"{Path(name).stem}_viewer{k}.png"
        page.screenshot(path=str(shots / f"{Path(name).stem}_page{k}.png"))
        info = {"width": round(box.get("width", 0)), "height": round(box.get("height", 0))}
        if info["width"] and info["height"]:
            cv.screenshot(path=str(shot))
            info.update(screenshot=str(shot), **pixel_stats(shot))
        viewer.append(info)
    result["viewer"] = viewer
    result["viewer_visible"] = any(v.get("distinct_colours", 0) > 20 for v in viewer)
    result["expects_viewer"] = any("show_in_notebook" in "".join(c["source"]) for _, c in code)
    return result


def shut_down_sessions(base: str, token: str) -> None:
    with urllib.request.urlopen(f"{base}/api/sessions?token={token}", timeout=10) as r:
        sessions = json.load(r)
    for sess in sessions:   # deleting a session shuts its kernel down
        req = urllib.request.Request(f"{base}/api/sessions/{sess['id']}?token={token}", method="DELETE")
        urllib.request.urlopen(req, timeout=30).close()
    time.sleep(2)


def pixel_stats(path: Path) -> dict:
    from PIL import Image
    img = Image.open(path).convert("RGB")
    small = img.resize((max(1, img.width // 4), max(1, img.height // 4)))
    colours = small.getcolors(maxcolors=1 << 20) or []
    return {"distinct_colours": len(colours),
            "most_common_share": round(max(c for c, _ in colours) / (small.width * small.height), 3)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("notebooks", nargs="+", type=Path)
    ap.add_argument("--quick", action="store_true", help="EXPLORE_KIT_QUICK=1 for the kernel")
    ap.add_argument("--port", type=int, default=8899)
    ap.add_argument("--token", default="abc")
    ap.add_argument("--shots", type=Path, default=Path("/tmp/browser_check"))
    ap.add_argument("--timeout", type=float, default=900, help="seconds per notebook")
    args = ap.parse_args()

    args.shots.mkdir(parents=True, exist_ok=True)
    root = Path(tempfile.mkdtemp(prefix="browser_check_nb_"))
    for nb in args.notebooks:
        shutil.copy(nb, root / nb.name)
    lab = start_lab(root, args.port, args.token, args.quick, args.shots / "jupyter.log")
    base = f"http://127.0.0.1:{args.port}"
    blocked: list[str] = []
    results = []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})

            def offline(route):
                host = urlparse(route.request.url).hostname or ""
                if route.request.url.startswith(("data:", "blob:")) or host in LOCAL_HOSTS:
                    route.continue_()
                else:
                    blocked.append(route.request.url)
                    route.abort()

            page.route("**/*", offline)
            page.on("console", lambda m: m.type == "error" and print("  console error:", m.text[:300]))
            for nb in args.notebooks:
                print(f"== {nb.name}", flush=True)
                r = run_notebook(page, base, args.token, nb.name, root, args.shots, args.timeout)
                r["blocked_requests"] = list(blocked)
                blocked.clear()
                print(json.dumps(r, indent=1), flush=True)
                results.append(r)
                # Shut the kernel down before the next notebook (the machine is small).
                # Close the tab and shut its kernel down before the next notebook (a small machine).
                page.evaluate("() => window.jupyterapp.shell.currentWidget.dispose()")
                shut_down_sessions(base, args.token)
            browser.close()
    finally:
        lab.terminate()
        try:
            lab.wait(timeout=20)
        except subprocess.TimeoutExpired:
            lab.kill()
    (args.shots / "results.json").write_text(json.dumps(results, indent=1))
    ok = all(r["ran_top_to_bottom"] and (r["viewer_visible"] or not r["expects_viewer"]) for r in results)
    print("ALL OK" if ok else "SOME FAILED", f"(saved notebooks in {root}, shots in {args.shots})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
