"""Grade submitted notebooks: run each one headless and write one row per student and exercise.

    explore-kit grade SUBMISSIONS --out grades.csv [--full] [--timeout 600]

SUBMISSIONS is one notebook, a folder of notebooks (one per student: `alice.ipynb`, the
student named by the file) or a folder of folders (one per student: `alice/02_rl_loop.ipynb`,
the student named by the folder). Each notebook is run as nbgrader's autograder runs one: with
nbclient, in a fresh kernel, every cell in order, an error not stopping the run
(`allow_errors`), a cell that runs over `timeout` seconds interrupted; quick mode
(EXPLORE_KIT_QUICK=1, as `make test` runs the notebooks) unless `quick=False`. The kernel works in
a temporary folder, so a notebook's `runs/` never lands among the submissions. No widget needs a
browser: a widget is only an output of the cell that makes it.

After the last cell the grader asks the kernel for its scoreboards
(`scoreboard.graded_results`): an exercise whose check passed is "passed" (score 1, or 0 when
its answer was shown with `show_answer` before it passed), one whose check met an unchanged stub
or never ran is "not attempted", any other "failed". The rows follow nbgrader's names for the
points (`score`, `max_score`); which notebook a submission is comes from its
`exercises.Scoreboard("NN", ...)` line, or else from a file name starting with NN.

The grade trusts the kernel: student code runs there and could fake a scoreboard, as with
nbgrader and otter-grader without hidden tests. 01 Exercise 4 (driving by hand in a widget) passes
headless only if the drive is in the notebook's code: button presses are not saved in a notebook.
"""

from __future__ import annotations

import copy
import csv
import json
import os
import re
import sys
import tempfile
from pathlib import Path

from explore_kit.config import QUICK_ENV_VAR

COLUMNS = ("student", "notebook", "exercise", "status", "score", "max_score", "answer_shown", "message")
PASSED, FAILED, NOT_ATTEMPTED = "passed", "failed", "not attempted"
_MARKER = "EXPLORE_KIT_GRADE_RESULTS "
_REPORT_CELL = ("import json as _json\nfrom explore_kit.course import scoreboard as _scoreboard\n"
                f"print({_MARKER!r} + _json.dumps(_scoreboard.graded_results()))")
_BOARD = re.compile(r"""Scoreboard\(\s*["'](\d\d)["']""")


def exercise_counts() -> dict[str, int]:
    """{notebook: number of exercises}, from the checks `exercises` names (check_ex_NN_K)."""
    from explore_kit.course import exercises

    counts: dict[str, int] = {}
    for name in dir(exercises):
        match = re.fullmatch(r"check_ex_(\d\d)_(\d+)", name)
        if match:
            counts[match[1]] = max(counts.get(match[1], 0), int(match[2]))
    return counts


def find_submissions(path: Path) -> list[tuple[str, Path]]:
    """(student, notebook) pairs under `path`, sorted; ValueError in one sentence if there are none."""
    path = Path(path)
    if not path.exists():
        raise ValueError(f"{path}: no such file or folder of submissions")
    if path.is_file():
        if path.suffix != ".ipynb":
            raise ValueError(f"{path} is not a notebook (.ipynb) nor a folder of them")
        return [(path.stem, path)]
    found = []
    for entry in sorted(path.iterdir()):
        if entry.is_file() and entry.suffix == ".ipynb":
            found.append((entry.stem, entry))
        elif entry.is_dir() and not entry.name.startswith("."):
            found += [(entry.name, nb) for nb in sorted(entry.glob("*.ipynb"))]
    if not found:
        raise ValueError(f"{path} holds no notebook (.ipynb), directly or one folder down")
    return found


def read_notebook(path: Path):
    """The notebook at `path` (nbformat 4); ValueError in one sentence if it is not one."""
    import nbformat

    try:
        return nbformat.reads(Path(path).read_text(encoding="utf-8"), as_version=4)
    except (ValueError, UnicodeDecodeError) as error:   # json.JSONDecodeError is a ValueError
        raise ValueError(f"{path} is not a notebook: its text is not notebook JSON ({error})") from None
    except Exception as error:   # nbformat's own validation errors
        raise ValueError(f"{path} is not a notebook the grader can read ({type(error).__name__})") from None


def notebook_id(notebook, path: Path) -> str | None:
    """Which course notebook this is ("02"): its Scoreboard line, else its file name's NN_ prefix."""
    for cell in notebook.cells:
        if cell.cell_type == "code":
            match = _BOARD.search(cell.source)
            if match:
                return match[1]
    match = re.match(r"(\d\d)_", Path(path).name)
    return match[1] if match else None


def run_notebook(notebook, quick: bool = True, timeout: int = 600) -> tuple[dict, str | None]:
    """Run `notebook` headless in a fresh kernel of this Python; (its kernel's graded_results,
    the first error in words or None)."""
    from nbclient import NotebookClient
    from nbclient.exceptions import DeadKernelError

    import nbformat

    notebook = copy.deepcopy(notebook)   # outputs go to the copy
    notebook.cells.append(nbformat.v4.new_code_cell(_REPORT_CELL))
    env = dict(os.environ, **({QUICK_ENV_VAR: "1"} if quick else {QUICK_ENV_VAR: "0"}))
    from explore_kit.store import reference

    if reference.has_reference():   # the kernel works in a temporary folder: lend it the grader's results
        env.setdefault(reference.RESULTS_ENV_VAR, str(reference.RESULTS_DIR))
    with tempfile.TemporaryDirectory(prefix="explore_kit_grade_") as workdir:
        client = NotebookClient(notebook, timeout=timeout, allow_errors=True, interrupt_on_timeout=True,
                                kernel_manager_class=_this_python_kernel_manager(),
                                resources={"metadata": {"path": workdir}})
        try:
            client.execute(env=env)
        except DeadKernelError as error:
            return {}, f"the kernel died: {error}"
    return _results_of(notebook), _first_error(notebook)


def _this_python_kernel_manager():
    """A KernelManager class whose kernel is this Python (the grader's own environment), whatever
    kernel the notebook's metadata names."""
    from jupyter_client.kernelspec import KernelSpec, KernelSpecManager
    from jupyter_client.manager import KernelManager

    class ThisPythonSpecs(KernelSpecManager):
        def get_kernel_spec(self, kernel_name):
            return KernelSpec(argv=[sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                              display_name="Python (explore-kit grade)", language="python")

    class ThisPythonKernel(KernelManager):
        def __init__(self, **kwargs):
            kwargs.setdefault("kernel_spec_manager", ThisPythonSpecs())
            super().__init__(**kwargs)

    return ThisPythonKernel


def _results_of(notebook) -> dict:
    for output in notebook.cells[-1].get("outputs", []):
        text = output.get("text", "")
        if output.get("output_type") == "stream" and _MARKER in text:
            return json.loads(text.split(_MARKER, 1)[1])
    return {}


def _first_error(notebook) -> str | None:
    for i, cell in enumerate(notebook.cells[:-1]):
        for output in cell.get("outputs", []):
            if output.get("output_type") == "error":
                return f"cell {i} raised {output.get('ename')}: {output.get('evalue', '')}"[:300]
    return None


def exercise_rows(student: str, notebook: str, count: int, results: dict, error: str | None) -> list[dict]:
    """One row per exercise 1..count of `notebook` from the kernel's graded results."""
    graded = {e["number"]: e for e in results.get(notebook, {}).get("exercises", [])}
    rows = []
    for number in range(1, count + 1):
        e = graded.get(number)
        if e is None:
            status, score, shown = NOT_ATTEMPTED, 0, False
            message = "its check did not run" + (f" ({error})" if error else "")
        else:
            status = PASSED if e["passed"] else (FAILED if e["attempted"] else NOT_ATTEMPTED)
            shown = bool(e["answer_shown"])
            score = int(e["passed"] and not shown)
            message = ("answer shown before passing; " if shown else "") + e["message"]
        rows.append({"student": student, "notebook": notebook, "exercise": f"{notebook}.{number}",
                     "status": status, "score": score, "max_score": 1, "answer_shown": shown,
                     "message": message})
    return rows


def grade(submissions: Path, quick: bool = True, timeout: int = 600, progress=None) -> list[dict]:
    """Every row of every submission under `submissions` (see the module's docstring).
    progress: called with (student, notebook path, seconds) after each notebook, or None."""
    import time

    counts = exercise_counts()
    pairs = find_submissions(submissions)
    notebooks = [(student, path, read_notebook(path)) for student, path in pairs]   # refuse bad JSON first
    rows = []
    for student, path, notebook in notebooks:
        number = notebook_id(notebook, path)
        if number not in counts:
            raise ValueError(f"{path} is not one of the course's notebooks (no exercises.Scoreboard(\"NN\", ...) "
                             f"line and no NN_ file name)")
        start = time.perf_counter()
        results, error = run_notebook(notebook, quick=quick, timeout=timeout)
        rows += exercise_rows(student, number, counts[number], results, error)
        if progress is not None:
            progress(student, path, time.perf_counter() - start)
    return rows


def write_csv(rows: list[dict], out: Path) -> Path:
    """Write the rows as CSV with the header COLUMNS; the folder must exist."""
    out = Path(out)
    if not out.parent.is_dir():
        raise ValueError(f"{out.parent}: no such folder for the grades")
    with out.open("w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    return out


def totals(rows: list[dict]) -> dict[str, tuple[int, int]]:
    """{student: (score, max_score)} over the rows."""
    out: dict[str, tuple[int, int]] = {}
    for row in rows:
        got, most = out.get(row["student"], (0, 0))
        out[row["student"]] = (got + int(row["score"]), most + int(row["max_score"]))
    return out
