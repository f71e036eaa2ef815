"""Run every section of every notebook on its own, after the set-up cells alone, and time it.

    python scripts/run_sections.py [--edition student|instructor] [--out results/lab/sections.json]
                                   [NOTEBOOK ...]

A lab plan skips sections, so each `## ` section must run with only the set-up cells (those
before the first `## ` heading) run before it; tests/test_notebook_sections.py checks that from
the code, this script by running it. Each section gets a fresh kernel in quick mode
(EXPLORE_KIT_QUICK=1, no viewer), in the student edition by default (the answers removed, as a
student runs it), and its wall time [s] without the set-up's. The JSON file holds, per notebook,
the set-up's time and each section's title, time and whether it ran without an error, with the
commit and the command; LAB.md's plan is made from it. Exit 1 if any section failed.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from test_notebook_sections import cell_text  # noqa: E402  (one definition of a cell's code)

from explore_kit.course.student_edition import student_notebook  # noqa: E402


def split_sections(notebook) -> tuple[list, list[tuple[str, list]]]:
    """(set-up cells, [(section title, its cells)]) by the `## ` headings of markdown cells."""
    setup, found = [], []
    for cell in notebook.cells:
        text = cell_text(cell).lstrip()
        if cell.cell_type == "markdown" and text.startswith("## "):
            found.append((text.split("\n", 1)[0][3:].strip(), [cell]))
        elif found:
            found[-1][1].append(cell)
        else:
            setup.append(cell)
    return setup, found


def run_cells(notebook, cells, cwd: Path, timeout_s: int = 600) -> tuple[float, str | None]:
    """(wall time [s], None or the error's first line) of running `cells` in a fresh kernel."""
    piece = nbformat.v4.new_notebook(metadata=notebook.metadata, cells=[nbformat.from_dict(c) for c in cells])
    started = time.perf_counter()
    try:
        NotebookClient(piece, timeout=timeout_s, kernel_name="python3",
                       resources={"metadata": {"path": str(cwd)}}).execute()
        error = None
    except Exception as exc:  # a failed cell: report it, go on with the next section
        error = str(exc).strip().split("\n")[-1][:300]
    return time.perf_counter() - started, error


def time_notebook(path: Path, edition: str) -> dict:
    notebook = nbformat.read(path, as_version=4)
    if edition == "student":
        notebook = nbformat.from_dict(student_notebook(json.loads(path.read_text()), path.name))
    setup, sections = split_sections(notebook)
    setup_s, setup_error = run_cells(notebook, setup, path.parent)
    rows = []
    for title, cells in sections:
        if not any(c.cell_type == "code" for c in cells):
            rows.append({"section": title, "seconds": 0.0, "ok": True, "code_cells": 0})
            continue
        total_s, error = run_cells(notebook, setup + cells, path.parent)
        rows.append({"section": title, "seconds": round(max(total_s - setup_s, 0.0), 1), "ok": error is None,
                     "error": error, "code_cells": sum(c.cell_type == "code" for c in cells)})
        print(f"  {path.stem} · {title}: {rows[-1]['seconds']:.1f} s {'ok' if error is None else 'FAILED: ' + error}",
              flush=True)
    return {"notebook": path.stem, "setup_seconds": round(setup_s, 1), "setup_error": setup_error,
            "sections": rows}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("notebooks", nargs="*", type=Path)
    parser.add_argument("--edition", choices=("student", "instructor"), default="student")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "lab" / "sections.json")
    args = parser.parse_args(argv)
    paths = args.notebooks or sorted((ROOT / "notebooks").glob("*.ipynb"))
    os.environ.update(EXPLORE_KIT_QUICK="1", EXPLORE_KIT_NO_VIEWER="1")
    started = time.perf_counter()
    with tempfile.TemporaryDirectory():
        found = [time_notebook(p, args.edition) for p in paths]
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({
        "command": "python scripts/run_sections.py " + " ".join(sys.argv[1:]), "commit": commit,
        "edition": args.edition, "mode": "quick", "cpus": os.cpu_count(),
        "load_average_at_end": os.getloadavg()[0], "wall_s": round(time.perf_counter() - started),
        "notebooks": found}, indent=1) + "\n")
    failed = [f"{n['notebook']} · {s['section']}" for n in found for s in n["sections"] if not s["ok"]]
    failed += [f"{n['notebook']} · set-up" for n in found if n["setup_error"]]
    print(f"{sum(len(n['sections']) for n in found)} sections in {len(found)} notebooks, "
          f"{len(failed)} failed{': ' + '; '.join(failed) if failed else ''}; written to {args.out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
