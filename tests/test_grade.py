"""`explore-kit grade`: the untouched handout (`explore-kit handout`, the student edition of
the notebooks) scores 0, the instructor notebook full marks, a prepared set of wrong answers
exactly the expected rows, and bad input is refused in one sentence. Running a notebook takes 12
to 25 s, so these tests grade three runs in all: the handout's 06 (the fastest with exercises,
it reads results/) untouched and the instructor's 06, and the handout's 02 with wrong answers
written into its stubs. A full run over every notebook is in LAB.md, with its time."""

import argparse
import sys
import csv
import json
from pathlib import Path

import pytest

from explore_kit import cli_grade
from explore_kit.course import grade
from explore_kit.course.handout import write_handout

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"


@pytest.fixture(scope="module")
def handout(tmp_path_factory) -> Path:
    """The handout students get, written once for this module (about a second)."""
    return write_handout(tmp_path_factory.mktemp("h") / "handout", source=ROOT).out


def handout_notebook(handout: Path, name: str) -> dict:
    return json.loads((handout / name).read_text())


def write(notebook: dict, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(notebook, indent=1))
    return path


def replace_in_cells(notebook: dict, old: str, new: str) -> dict:
    """`notebook` with `old` replaced by `new` in the one code cell that holds it."""
    hits = [c for c in notebook["cells"] if c["cell_type"] == "code" and old in "".join(c["source"])]
    assert len(hits) == 1, f"{old!r} is in {len(hits)} cells"
    hits[0]["source"] = "".join(hits[0]["source"]).replace(old, new)
    return notebook


def wrong_answers_02(handout: Path) -> dict:
    """The handout's 02 with: Ex 1 the plain sum (wrong), Ex 2 the stub left, Ex 3 the right
    answer, Ex 4 a reward that pays for where the robot is (nonsense)."""
    nb = handout_notebook(handout, "02_rl_loop.ipynb")
    replace_in_cells(nb, 'raise NotImplementedError("Exercise 1: your code here")', "return sum(rewards)")
    replace_in_cells(nb, "START_MINUS_RANDOM = None   # Exercise 3",
                     'START_MINUS_RANDOM = {m: episode_stats(baseline[m, "map start"])["mean"] - '
                     'episode_stats(baseline[m, "random starts"])["mean"] for m in ("map1", "map2")}\n#')
    replace_in_cells(nb, 'raise NotImplementedError("Exercise 4: your code here")', 'return info["pose"][0]')
    return nb


def run_command(argv: list[str]) -> int:
    """`explore-kit grade ARGV` as explore_kit.cli runs it (a ValueError: one line, exit 2)."""
    parser = argparse.ArgumentParser(prog="explore-kit")
    cli_grade.add_parsers(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as err:
        print(f"explore-kit {args.command}: {err}", file=sys.stderr)
        return 2


def read_rows(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def test_the_command_grades_the_untouched_handout_to_0_and_the_instructor_to_full_marks(handout, tmp_path, capsys):
    subs = tmp_path / "submissions"
    write(handout_notebook(handout, "06_generalization.ipynb"), subs / "untouched" / "06_generalization.ipynb")
    write(json.loads((NOTEBOOKS / "06_generalization.ipynb").read_text()), subs / "instructor.ipynb")
    out = tmp_path / "grades.csv"
    assert run_command(["grade", str(subs), "--out", str(out)]) == 0
    rows = read_rows(out)
    assert list(rows[0]) == list(grade.COLUMNS)
    table = {(r["student"], r["exercise"]): (r["status"], r["score"]) for r in rows}
    assert table == {**{("instructor", f"06.{k}"): ("passed", "1") for k in (1, 2, 3)},
                     **{("untouched", f"06.{k}"): ("not attempted", "0") for k in (1, 2, 3)}}
    printed = capsys.readouterr().out
    assert "instructor: 3 of 3" in printed and "untouched: 0 of 3" in printed


def test_wrong_answers_give_exactly_the_expected_rows(handout, tmp_path):
    path = write(wrong_answers_02(handout), tmp_path / "bob.ipynb")
    rows = grade.grade(path)
    got = [(r["student"], r["exercise"], r["status"], r["score"]) for r in rows]
    assert got == [("bob", "02.1", "failed", 0), ("bob", "02.2", "not attempted", 0),
                   ("bob", "02.3", "passed", 1), ("bob", "02.4", "failed", 0)]
    assert "plain sum" in rows[0]["message"]
    assert "where the robot is" in rows[3]["message"]


def test_a_missing_path_and_a_notebook_that_is_not_json_are_refused_in_one_sentence(tmp_path, capsys):
    with pytest.raises(ValueError, match="no such file or folder of submissions"):
        grade.grade(tmp_path / "nowhere")
    bad = tmp_path / "subs" / "alice.ipynb"
    bad.parent.mkdir()
    bad.write_text('{"cells": [')
    with pytest.raises(ValueError, match="is not a notebook: its text is not notebook JSON"):
        grade.grade(bad.parent)
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="holds no notebook"):
        grade.find_submissions(tmp_path / "empty")
    assert run_command(["grade", str(tmp_path / "nowhere"), "--out", str(tmp_path / "g.csv")]) == 2
    assert "explore-kit grade: " in capsys.readouterr().err


def test_the_kit_s_command_line_has_grade():
    from explore_kit import cli

    assert "grade" in cli.build_parser()._subparsers._group_actions[0].choices


def test_a_notebook_outside_the_course_is_refused(tmp_path):
    import nbformat

    path = tmp_path / "essay.ipynb"
    path.write_text(nbformat.writes(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1 + 1")])))
    with pytest.raises(ValueError, match="is not one of the course's notebooks"):
        grade.grade(path)


def test_the_rows_of_a_notebook_whose_checks_never_ran():
    rows = grade.exercise_rows("carol", "03", 2, {}, "cell 4 raised NameError: name 'x' is not defined")
    assert [r["status"] for r in rows] == ["not attempted", "not attempted"]
    assert "NameError" in rows[0]["message"]
    shown = {"03": {"count": 2, "exercises": [
        {"number": 1, "passed": True, "attempted": True, "answer_shown": True, "message": "ok"},
        {"number": 2, "passed": False, "attempted": True, "answer_shown": False, "message": "no"}]}}
    rows = grade.exercise_rows("carol", "03", 2, shown, None)
    assert [(r["status"], r["score"]) for r in rows] == [("passed", 0), ("failed", 0)]
    assert rows[0]["message"].startswith("answer shown before passing")
