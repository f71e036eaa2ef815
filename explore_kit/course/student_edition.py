"""The student edition of a notebook: the instructor's answers removed, the checks kept.

The notebooks in notebooks/ are the instructor edition. In them an answer is marked in one of
two ways, and both are removed:

* in a code cell, the lines from `### BEGIN ANSWER` to `### END ANSWER` (both included); the
  stub above them (`EX1_MAP = None`, `raise NotImplementedError(...)`) is what the student
  gets, and the exercise's check cell, which stays, then reports the exercise as not passed;
* in a markdown cell, every `<details><summary>Answer</summary> ... </details>` block (the
  folded reference answers and their explanations).

A cell that is empty afterwards is dropped. Outputs are cleared. The links to the glossary
point beside the notebook (the edition copies it there) and the links to the instructors'
LAB.md are dropped. `write_student_edition` writes a folder of them (`make student`,
`explore-kit handout`).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

BEGIN, END = "### BEGIN ANSWER", "### END ANSWER"
DETAILS = re.compile(r"<details>\s*<summary>\s*Answer\s*</summary>.*?</details>\s*", re.S | re.I)
LINKS = (("](../GLOSSARY.md)", "](GLOSSARY.md)"),)   # the glossary is copied beside the notebooks
INSTRUCTOR_LINK = re.compile(r"\s*Instructors: \[LAB\.md\]\(\.\./LAB\.md\)\.")
NOTE = ("\n\n*Student edition: the reference answers are removed; each exercise's check cell "
        "tells you whether your answer passes, and the last cell counts them.*")
NOTEBOOK_GLOB = "[0-9]*.ipynb"
"""The course's notebooks in a folder: 00_quickstart.ipynb, 01_environment.ipynb, ..."""


def source(cell) -> str:
    """A cell's text, whether stored as one string or as a list of lines."""
    return cell["source"] if isinstance(cell["source"], str) else "".join(cell["source"])


def strip_code(text: str, where: str) -> str:
    """The code without its answer blocks; ValueError naming `where` if the markers do not pair."""
    kept, inside = [], False
    for line in text.split("\n"):
        marker = line.strip()
        if marker.startswith(BEGIN):
            if inside:
                raise ValueError(f"{where}: {BEGIN} inside an answer block")
            inside = True
        elif marker.startswith(END):
            if not inside:
                raise ValueError(f"{where}: {END} without {BEGIN}")
            inside = False
        elif not inside:
            kept.append(line)
    if inside:
        raise ValueError(f"{where}: {BEGIN} without {END}")
    return "\n".join(kept).rstrip("\n")


def strip_markdown(text: str) -> str:
    """Markdown without its folded answers and the instructors' link, the glossary linked beside."""
    text = INSTRUCTOR_LINK.sub("", DETAILS.sub("", text)).rstrip()
    for old, new in LINKS:
        text = text.replace(old, new)
    return text


def student_notebook(notebook: dict, name: str) -> dict:
    """A copy of `notebook` (named `name` in errors) with the answers removed and the outputs cleared."""
    cells = []
    for i, cell in enumerate(notebook["cells"]):
        text = source(cell)
        if cell["cell_type"] == "code":
            text = strip_code(text, f"{name} cell {i}")
        elif cell["cell_type"] == "markdown":
            text = strip_markdown(text)
        if not text.strip():
            continue
        new = {k: v for k, v in cell.items() if k not in ("outputs", "execution_count", "source")}
        new["source"] = text
        if cell["cell_type"] == "code":
            new["outputs"], new["execution_count"] = [], None
        cells.append(new)
    if cells and cells[0]["cell_type"] == "markdown":
        cells[0]["source"] += NOTE
    return {**notebook, "cells": cells}


def leftover_answers(notebook: dict) -> list[str]:
    """What still looks like an answer (for the check after writing; empty is right)."""
    found = []
    for i, cell in enumerate(notebook["cells"]):
        text = source(cell)
        if BEGIN in text or END in text or re.search(r"<summary>\s*Answer", text, re.I):
            found.append(f"cell {i}")
    return found


def course_notebooks(folder: Path) -> list[Path]:
    """The course's notebooks in `folder`, sorted; ValueError in one sentence if there are none."""
    paths = sorted(Path(folder).glob(NOTEBOOK_GLOB))
    if not paths:
        raise ValueError(f"{folder} holds no course notebook (NN_name.ipynb)")
    return paths


def write_student_edition(src: Path, out: Path) -> list[tuple[Path, int, int]]:
    """Write the student edition of every course notebook in `src` into the folder `out` (made if
    missing; its notebooks of the same names are replaced). Every notebook is converted and checked
    before any is written. Returns (written path, cells kept, cells removed) per notebook; ValueError in
    one sentence for unpaired markers, an answer left, or `out` being `src`."""
    src, out = Path(src), Path(out)
    if out.resolve() == src.resolve():
        raise ValueError("--out must not be the instructor notebooks' folder")
    editions = []
    for path in course_notebooks(src):
        original = json.loads(path.read_text(encoding="utf-8"))
        student = student_notebook(original, path.name)
        left = leftover_answers(student)
        if left:
            raise ValueError(f"{path.name}: answers left in {', '.join(left)}")
        editions.append((path.name, student, len(original["cells"]) - len(student["cells"])))
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, student, removed in editions:
        target = out / name
        with target.open("w", encoding="utf-8") as f:
            json.dump(student, f, indent=1, ensure_ascii=False)
            f.write("\n")
        written.append((target, len(student["cells"]), removed))
    return written
