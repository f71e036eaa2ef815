"""Each section of a notebook runs on its own: after the set-up cells alone.

A section is a markdown cell whose first line starts with `## ` and the cells after it, up to the
next such cell; the set-up is every cell before the first section (the title, the imports, the
quick-mode switch). A lab plan that skips a section must not break a later one, so a name a
section's code reads must be bound in the set-up or earlier in the same section, never only in
another section. This is checked from the code (Python's ast), without running it: a name read
in a cell and bound nowhere before it in the set-up or the section is an error.
"""

from __future__ import annotations

import ast
import re
import builtins
import json
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))
IPYTHON_NAMES = {"display", "get_ipython", "In", "Out", "_"}


def cell_text(cell: dict) -> str:
    text = cell["source"] if isinstance(cell["source"], str) else "".join(cell["source"])
    # IPython magics and shell lines are not Python.
    return "\n".join(line for line in text.split("\n") if not line.lstrip().startswith(("%", "!")))


def sections(notebook: dict) -> list[tuple[str, list[str]]]:
    """[(title, [code of each code cell])]: the set-up first (title "set-up"), then each `## `
    section in order."""
    found: list[tuple[str, list[str]]] = [("set-up", [])]
    for cell in notebook["cells"]:
        text = cell_text(cell)
        if cell["cell_type"] == "markdown" and text.lstrip().startswith("## "):
            found.append((text.lstrip().split("\n", 1)[0][3:].strip(), []))
        elif cell["cell_type"] == "code":
            found[-1][1].append(text)
    return found


def bound_names(tree: ast.AST) -> set[str]:
    """Every name the code binds anywhere (assignments, loops, imports, defs, arguments,
    comprehension variables): a deliberately generous set, so that an error is a real one."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
            names.add(node.id)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((alias.asname or alias.name).split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ExceptHandler) and node.name:
            names.add(node.name)
        elif isinstance(node, (ast.Global, ast.Nonlocal)):
            names.update(node.names)
        elif isinstance(node, ast.MatchAs) and node.name:
            names.add(node.name)
    return names


def read_names(tree: ast.AST) -> set[str]:
    return {node.id for node in ast.walk(tree)
            if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load)}


def names_from_elsewhere(notebook: dict) -> list[str]:
    """One line per section that reads a name bound neither in the set-up nor earlier in itself:
    'section title: name, name'. Empty when every section runs after the set-up alone."""
    parsed = [(title, [ast.parse(code) for code in codes]) for title, codes in sections(notebook)]
    known = set(dir(builtins)) | IPYTHON_NAMES
    for tree in parsed[0][1]:
        known |= bound_names(tree)
    problems = []
    for title, trees in parsed[1:]:
        have, missing = set(known), []
        for tree in trees:
            local = bound_names(tree)
            missing += sorted(read_names(tree) - have - local - set(missing))
            have |= local
        if missing:
            problems.append(f"{title}: {', '.join(missing)}")
    return problems


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_each_section_runs_after_the_set_up_alone(path):
    problems = names_from_elsewhere(json.loads(path.read_text()))
    assert not problems, (f"{path.name}: these sections read names bound only in another section "
                          f"(bind them in the set-up or in the section): " + "; ".join(problems))


def _notebook(*cells: tuple[str, str]) -> dict:
    return {"cells": [{"cell_type": kind, "source": text} for kind, text in cells]}


def test_the_check_finds_a_name_from_another_section():
    notebook = _notebook(("code", "import numpy as np\nSEED = 0"),
                         ("markdown", "## 1. Make it"), ("code", "env = np.zeros(SEED)"),
                         ("markdown", "## 2. Use it"), ("code", "print(env, len([x for x in env]))"))
    assert names_from_elsewhere(notebook) == ["2. Use it: env"]


def test_the_check_accepts_names_of_the_set_up_and_of_the_section_itself():
    notebook = _notebook(("code", "%matplotlib inline\nfrom math import pi"),
                         ("markdown", "## 1. A section"),
                         ("code", "def area(r):\n    return pi * r * r"), ("code", "print(area(2))"),
                         ("markdown", "### a sub-heading stays in the section"), ("code", "area(1)"))
    assert names_from_elsewhere(notebook) == []


def section_titles(notebook: dict) -> list[str]:
    return [title for title, _ in sections(notebook)[1:]]


QUESTION = re.compile(r"^\s*\d+\.\s+\S", re.M)
FOLDED_ANSWER = re.compile(r"<details>\s*<summary>\s*Answer\s*</summary>.*?</details>", re.S | re.I)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_each_notebook_ends_with_a_summary_a_quiz_and_the_count(path):
    notebook = json.loads(path.read_text())
    assert section_titles(notebook)[-3:] == ["Summary", "Quiz", "How many exercises passed?"], (
        f"{path.name}: the last sections must be Summary, Quiz and the exercise count")
    quiz = next(cell_text(c) for c in notebook["cells"]
                if c["cell_type"] == "markdown" and cell_text(c).lstrip().startswith("## Quiz"))
    assert len(QUESTION.findall(FOLDED_ANSWER.sub("", quiz))) == 3, f"{path.name}: the quiz must ask 3 numbered questions"
    assert len(FOLDED_ANSWER.findall(quiz)) == 3, f"{path.name}: each quiz question needs its folded answer"
