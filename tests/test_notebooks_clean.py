"""Notebooks are committed without outputs, and each has the kit's shape: exercises, and check
cells that assert."""

import json
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 1


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_stored_without_outputs(path):
    notebook = json.loads(path.read_text())
    code = [c for c in notebook["cells"] if c["cell_type"] == "code"]
    with_outputs = [i for i, c in enumerate(code) if c.get("outputs") or c.get("execution_count")]
    assert not with_outputs, f"{path.name}: code cells {with_outputs} have stored outputs; strip them"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_has_exercises_and_checks(path):
    notebook = json.loads(path.read_text())
    text = "\n".join("".join(c["source"]) for c in notebook["cells"])
    assert "xercise" in text, f"{path.name} has no exercises"
    assert "assert " in text, f"{path.name} has no assert cell"


# --- the instructor layer: header, scoreboard, checks that can fail, the student edition --------

import importlib.util
import re

ROOT = Path(__file__).resolve().parent.parent


def cells_of(path):
    notebook = json.loads(path.read_text())
    return [(c["cell_type"], "".join(c["source"])) for c in notebook["cells"]]


def student_edition():
    spec = importlib.util.spec_from_file_location("student_edition", ROOT / "scripts" / "student_edition.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_has_a_header_with_objectives_prerequisites_and_time(path):
    header = "\n".join(text for _, text in cells_of(path)[:2])
    for part in ("**Learning objectives.**", "**Prerequisites.**", "**Time.**", "minutes for a person",
                 "(../GLOSSARY.md)"):
        assert part in header, f"{path.name}: the header lacks {part!r}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_exercise_is_checked_and_the_last_cells_count_them(path):
    cells = cells_of(path)
    code = "\n".join(text for kind, text in cells if kind == "code")
    count = int(re.search(r'exercises\.Scoreboard\("\d\d", count=(\d+)\)', code).group(1))
    numbers = sorted(int(n) for n in re.findall(r"EX\.check\((\d+), exercises\.check_ex_\d\d_\d", code))
    assert numbers == list(range(1, count + 1)), f"{path.name}: checks {numbers} for {count} exercises"
    headings = re.findall(r"### Exercise (\d+)", "\n".join(text for kind, text in cells if kind == "markdown"))
    assert sorted(map(int, headings)) == list(range(1, count + 1)), f"{path.name}: exercise headings {headings}"
    last_code = [text for kind, text in cells if kind == "code"][-2:]
    assert any("EX.report()" in text for text in last_code), f"{path.name}: no scoreboard cell at the end"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_the_student_edition_has_no_answer_and_keeps_every_check(path):
    edition = student_edition()
    notebook = json.loads(path.read_text())
    student = edition.student_notebook(notebook, path.name)
    assert edition.leftover_answers(student) == []
    text = "\n".join("".join(c["source"]) for c in student["cells"])
    original = "\n".join("".join(c["source"]) for c in notebook["cells"])
    assert text.count("EX.check(") == original.count("EX.check(")
    assert "EX.report()" in text and "LAB.md" not in text
    assert "### BEGIN ANSWER" in original, f"{path.name}: the reference answers are not marked"
