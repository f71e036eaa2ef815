"""Write the student edition of the notebooks: the answers removed, the checks kept.

    python scripts/student_edition.py [--out runs/student] [--src notebooks]

The notebooks in notebooks/ are the instructor edition. In them an answer is marked in one of
two ways, and this script removes both:

* in a code cell, the lines from `### BEGIN ANSWER` to `### END ANSWER` (both included); the
  stub above them (`EX1_MAP = None`, `raise NotImplementedError(...)`) is what the student
  gets, and the exercise's check cell, which stays, then reports the exercise as not passed;
* in a markdown cell, every `<details><summary>Answer</summary> ... </details>` block (the
  folded reference answers and their explanations).

A cell that is empty afterwards is dropped. Outputs are cleared. The glossary is copied beside
the notebooks (their links point to it) and the links to the instructors' LAB.md are dropped. The student edition must pass
nbval in quick mode: the checks report a failed exercise without raising, and the last cell
of each notebook says "k of n exercises passed". `make student` runs this script.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "### BEGIN ANSWER", "### END ANSWER"
DETAILS = re.compile(r"<details>\s*<summary>\s*Answer\s*</summary>.*?</details>\s*", re.S | re.I)
LINKS = (("](../GLOSSARY.md)", "](GLOSSARY.md)"),)   # the glossary is copied beside the notebooks
INSTRUCTOR_LINK = re.compile(r"\s*Instructors: \[LAB\.md\]\(\.\./LAB\.md\)\.")
NOTE = ("\n\n*Student edition: the reference answers are removed; each exercise's check cell "
        "tells you whether your answer passes, and the last cell counts them.*")


def source(cell) -> str:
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
    text = INSTRUCTOR_LINK.sub("", DETAILS.sub("", text)).rstrip()
    for old, new in LINKS:
        text = text.replace(old, new)
    return text


def student_notebook(notebook: dict, name: str) -> dict:
    """A copy of `notebook` with the answers removed and the outputs cleared."""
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


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--src", type=Path, default=ROOT / "notebooks")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "student")
    args = parser.parse_args(argv)
    paths = sorted(args.src.glob("[0-9]*.ipynb"))
    if not paths:
        print(f"No notebooks in {args.src}.", file=sys.stderr)
        return 2
    if args.out.resolve() == args.src.resolve():
        print("--out must not be the instructor notebooks' folder.", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for path in paths:
        try:
            student = student_notebook(json.loads(path.read_text()), path.name)
        except ValueError as error:
            print(error, file=sys.stderr)
            return 1
        left = leftover_answers(student)
        if left:
            print(f"{path.name}: answers left in {', '.join(left)}", file=sys.stderr)
            return 1
        target = args.out / path.name
        with target.open("w") as f:
            json.dump(student, f, indent=1, ensure_ascii=False)
            f.write("\n")
        removed = len(json.loads(path.read_text())["cells"]) - len(student["cells"])
        print(f"{target}: {len(student['cells'])} cells ({removed} answer cells removed)")
    glossary = ROOT / "GLOSSARY.md"
    if glossary.is_file():
        (args.out / "GLOSSARY.md").write_text(glossary.read_text())
    print(f"Student edition in {args.out}. Check it: EXPLORE_KIT_QUICK=1 python -m pytest --nbval-lax {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
