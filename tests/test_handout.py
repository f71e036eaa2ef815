"""`explore-kit handout --out DIR`: what students get, and nothing they should not.

1. The handout holds the student notebooks, README.md (the students' part of LAB.md), the
   glossary and the part of results/ the notebooks read, marked so they find it.
2. The search for answers finds none in it: no answer marker, no line of the instructor
   notebooks' answer blocks, no line of tests/ or scripts/, no instructor-only line of LAB.md;
   and it finds each of them when one is planted in a copy.
3. Bad input is refused in one sentence and nothing is written: a non-empty --out, a file, a
   folder inside results/, no kit repository, a LAB.md without its student part.
4. The handout runs outside the checkout from a wheel of the kit (built from a copy of its
   sources) installed into a fresh venv (its dependencies lent from this venv by a .pth line):
   notebook 06 in quick mode reads the handout's results/, not the tiny fallback. About 16 s.
"""

import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

from explore_kit.cli import main
from explore_kit.course import handout as ho
from explore_kit.course.student_edition import BEGIN, END, source
from explore_kit.store import reference

ROOT = Path(__file__).resolve().parents[1]
SHORTEST = 25
"""Lines shorter than this [characters, stripped] are too common to be evidence of a leak."""


@pytest.fixture(scope="module")
def handout(tmp_path_factory) -> Path:
    return ho.write_handout(tmp_path_factory.mktemp("h") / "handout", source=ROOT).out


# --- the answer search ---------------------------------------------------------------------


def lines_of(text: str) -> set[str]:
    return {line.strip() for line in text.split("\n") if len(line.strip()) >= SHORTEST}


def answer_and_other_lines(notebook: dict) -> tuple[set[str], set[str]]:
    """(lines inside the notebook's answer blocks, lines outside them)."""
    inside, outside = set(), set()
    for cell in notebook["cells"]:
        text = source(cell)
        if cell["cell_type"] == "code":
            within = False
            for line in text.split("\n"):
                if line.strip().startswith((BEGIN, END)):
                    within = line.strip().startswith(BEGIN)
                elif len(line.strip()) >= SHORTEST:
                    (inside if within else outside).add(line.strip())
        else:
            for block in re.findall(r"<details>\s*<summary>\s*Answer.*?</details>", text, re.S | re.I):
                inside |= lines_of(block)
            outside |= lines_of(re.sub(r"<details>.*?</details>", "", text, flags=re.S))
    outside |= {line.replace("](../GLOSSARY.md)", "](GLOSSARY.md)") for line in outside}   # the glossary beside
    return inside, outside


def forbidden_lines() -> dict[str, str]:
    """{line: where it comes from} for every line the handout must not hold: the instructor
    notebooks' answers, tests/, scripts/, and LAB.md outside its student part, less the lines
    that the handout's own sources (notebooks outside answers, glossary, student part) hold too."""
    allowed = lines_of((ROOT / "GLOSSARY.md").read_text()) | lines_of(ho.student_part((ROOT / "LAB.md").read_text()))
    forbidden = {}
    for path in sorted((ROOT / "notebooks").glob("*.ipynb")):
        inside, outside = answer_and_other_lines(json.loads(path.read_text()))
        allowed |= outside
        forbidden.update({line: f"an answer in notebooks/{path.name}" for line in inside})
    for folder in ("tests", "scripts"):
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and path.suffix in (".py", ".sh", ".md", ".txt", ".json"):
                forbidden.update({line: f"{folder}/{path.name}" for line in lines_of(path.read_text())})
    lab = (ROOT / "LAB.md").read_text()
    instructor_only = lab.replace(lab[lab.index(ho.STUDENT_START):lab.index(ho.STUDENT_END)], "")
    forbidden.update({line: "LAB.md outside its student part" for line in lines_of(instructor_only)})
    return {line: where for line, where in forbidden.items() if line not in allowed}


def texts_of(folder: Path):
    """(path, text) of every text file under `folder`; a notebook's text is its cells' sources."""
    for path in sorted(folder.rglob("*")):
        if not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:   # policies (.pt), the recording (.rrd)
            continue
        if path.suffix == ".ipynb":
            text = "\n".join(source(cell) for cell in json.loads(text)["cells"])
        yield path, text


def answers_in(folder: Path) -> list[str]:
    """What in `folder` is an answer or instructor material, as 'file: what'; empty is right."""
    forbidden = forbidden_lines()
    found = [f"{p.relative_to(folder)}: a {p.suffix} file" for p in sorted(folder.rglob("*"))
             if p.suffix in (".py", ".pyc", ".sh")]   # tests, scripts, the kit's own code
    markers = re.compile(rf"{re.escape(BEGIN)}|{re.escape(END)}|<summary>\s*Answer", re.I)
    for path, text in texts_of(folder):
        name = path.relative_to(folder)
        found += [f"{name}: the marker {m!r}" for m in markers.findall(text)]
        found += [f"{name}: {line[:60]!r} from {forbidden[line]}" for line in sorted(lines_of(text) & forbidden.keys())]
    return found


def test_the_search_for_answers_in_the_handout_finds_none(handout):
    sources = {where.split(" in ")[-1].split("/")[0] for where in forbidden_lines().values()}
    notebooks = {f"notebooks/{p.name}" for p in (ROOT / "notebooks").glob("*.ipynb")}
    assert sources >= {"tests", "scripts", "LAB.md outside its student part"} and notebooks <= {
        where.split(" in ")[-1] for where in forbidden_lines().values()}   # something to look for in each
    assert answers_in(handout) == []


def plant(handout: Path, tmp_path: Path, name: str, text: str) -> Path:
    """A copy of the handout with `text` added as a last cell of notebook `name` (or to the file `name`)."""
    copy = tmp_path / "copy"
    shutil.copytree(handout, copy)
    path = copy / name
    if path.suffix == ".ipynb":
        notebook = json.loads(path.read_text())
        notebook["cells"].append({"cell_type": "code", "metadata": {}, "outputs": [], "execution_count": None,
                                  "source": text})
        path.write_text(json.dumps(notebook))
    else:
        path.write_text(path.read_text() + "\n" + text + "\n")
    return copy


def an_answer_line() -> str:
    inside, outside = answer_and_other_lines(json.loads((ROOT / "notebooks" / "02_rl_loop.ipynb").read_text()))
    return sorted(inside - outside)[0]


@pytest.mark.parametrize("name, text, what", [
    ("02_rl_loop.ipynb", "ANSWER_LINE", "from an answer in notebooks/02_rl_loop.ipynb"),
    ("02_rl_loop.ipynb", "x = 1\n### BEGIN ANSWER\nx = 2\n### END ANSWER", "the marker '### BEGIN ANSWER'"),
    ("README.md", "<details><summary>Answer</summary> 42 </details>", "the marker '<summary>Answer'"),
    ("GLOSSARY.md", "LAB_LINE", "from LAB.md outside its student part"),
    ("results/manifest.json", "TEST_LINE", "from tests/test_handout.py"),
])
def test_the_search_finds_an_answer_planted_in_a_copy(handout, tmp_path, name, text, what):
    lab = ho.student_part((ROOT / "LAB.md").read_text())
    text = text.replace("ANSWER_LINE", an_answer_line())
    text = text.replace("LAB_LINE", next(line for line in (ROOT / "LAB.md").read_text().split("\n")
                                         if "A class of 40 handouts" in line))
    text = text.replace("TEST_LINE", 'return {line: where for line, where in forbidden.items() if line not in allowed}')
    assert "A class of 40 handouts" not in lab
    found = answers_in(plant(handout, tmp_path, name, text))
    assert len(found) >= 1 and all(f.startswith(name) for f in found), found
    assert any(what in f for f in found), found


def test_a_python_file_in_the_handout_is_found(handout, tmp_path):
    copy = tmp_path / "copy"
    shutil.copytree(handout, copy)
    (copy / "results" / "solutions.py").write_text("x = 1\n")
    assert answers_in(copy) == ["results/solutions.py: a .py file"]


# --- what is in it ---------------------------------------------------------------------------


def test_the_handout_holds_the_notebooks_readme_glossary_and_marked_results(handout):
    notebooks = sorted(p.name for p in (ROOT / "notebooks").glob("[0-9]*.ipynb"))
    assert sorted(p.name for p in handout.glob("*.ipynb")) == notebooks
    assert {p.name for p in handout.iterdir()} == {*notebooks, "README.md", "GLOSSARY.md", "results"}
    assert (handout / "GLOSSARY.md").read_text() == (ROOT / "GLOSSARY.md").read_text()
    readme = (handout / "README.md").read_text()
    assert readme.startswith("# ") and "show_answer" in readme and ho.STUDENT_END not in readme
    marker = json.loads((handout / "results" / reference.HANDOUT_MARKER).read_text())
    copied = sorted(p.relative_to(handout / "results").as_posix() for p in (handout / "results").rglob("*")
                    if p.is_file() and p.name != reference.HANDOUT_MARKER)
    assert marker["files"] == copied and marker["bytes"] == sum((handout / "results" / f).stat().st_size for f in copied)
    for name in copied:
        assert (handout / "results" / name).read_bytes() == (ROOT / "results" / name).read_bytes(), name
    assert marker["bytes"] < 40e6   # a subset: results/ is 69 MB


def test_every_results_file_a_notebook_names_is_in_the_handout(handout):
    """A cheap guard for RESULTS_FILES (measured by tracing the notebooks): each file name in the
    notebooks' code, their course modules or the runs they share (experiments/notebook_runs.py)
    that results/ holds is in the handout's results/."""
    literal = re.compile(r"""["']([\w./-]+\.(?:json|md|csv|rrd|png|pt|npz))["']""")
    texts = [source(c) for p in sorted((ROOT / "notebooks").glob("*.ipynb"))
             for c in json.loads(p.read_text())["cells"] if c["cell_type"] == "code"]
    texts += [p.read_text() for p in sorted((ROOT / "explore_kit" / "course").glob("ex*.py"))]
    texts.append((ROOT / "explore_kit" / "experiments" / "notebook_runs.py").read_text())
    named = {Path(name).name for text in texts for name in literal.findall(text)}
    in_results = {p.name for p in (ROOT / "results").rglob("*") if p.is_file()}
    in_handout = {p.name for p in (handout / "results").rglob("*") if p.is_file()}
    assert len(named & in_results) >= 10
    assert sorted((named & in_results) - in_handout) == []


def test_a_notebook_in_the_handout_finds_its_results_without_a_checkout(handout, tmp_path, monkeypatch):
    monkeypatch.delenv(reference.RESULTS_ENV_VAR, raising=False)
    monkeypatch.setattr(reference, "_CHECKOUT", tmp_path / "no_checkout")   # as after a pip install
    assert reference.find_results_dir(handout) == handout / "results"
    (handout / "results" / "sub").mkdir(exist_ok=True)
    try:
        assert reference.find_results_dir(handout / "results" / "sub") == handout / "results"
    finally:
        (handout / "results" / "sub").rmdir()
    assert reference.find_results_dir(tmp_path) == tmp_path / "no_checkout" / "results"   # no marker: none
    monkeypatch.setenv(reference.RESULTS_ENV_VAR, str(tmp_path))
    assert reference.find_results_dir(handout) == tmp_path.resolve()


# --- bad input -------------------------------------------------------------------------------


def one_sentence(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("explore-kit handout: ") and "\n" not in err and err.count(". ") == 0, err
    return err


def test_a_non_empty_out_or_a_file_is_refused_and_left_as_it_was(tmp_path, capsys):
    (tmp_path / "mine.txt").write_text("the instructor's notes")
    assert main(["handout", "--out", str(tmp_path)]) == 2
    assert "is not empty" in one_sentence(capsys)
    assert [p.name for p in tmp_path.iterdir()] == ["mine.txt"]
    assert (tmp_path / "mine.txt").read_text() == "the instructor's notes"
    assert main(["handout", "--out", str(tmp_path / "mine.txt")]) == 2
    assert "is a file" in one_sentence(capsys)
    assert main(["handout", "--out", str(ROOT / "results" / "handout")]) == 2
    assert "inside the source's results/" in one_sentence(capsys)
    assert not (ROOT / "results" / "handout").exists()


def test_without_a_kit_repository_it_says_where_to_run(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(ho, "_CHECKOUT", tmp_path / "site-packages")
    monkeypatch.chdir(tmp_path)
    assert main(["handout", "--out", str(tmp_path / "h")]) == 2
    assert "run it in the kit's repository or pass --source DIR" in one_sentence(capsys)
    assert main(["handout", "--out", str(tmp_path / "h"), "--source", str(tmp_path)]) == 2
    assert "is not the kit's repository: it lacks notebooks, results, GLOSSARY.md, LAB.md" in one_sentence(capsys)
    assert list(tmp_path.iterdir()) == []


def test_a_lab_md_without_its_student_part_writes_nothing(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("notebooks", "results"):
        (src / name).symlink_to(ROOT / name)
    shutil.copy(ROOT / "GLOSSARY.md", src)
    (src / "LAB.md").write_text("# A lab\n\nNo student part.\n")
    assert main(["handout", "--out", str(tmp_path / "h"), "--source", str(src)]) == 2
    assert "must hold the students' part once" in one_sentence(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["src"]   # no handout, no partial folder


# --- after a plain pip install, outside the checkout -----------------------------------------

RUN_NOTEBOOK = """
import sys, nbformat
from nbclient import NotebookClient
from explore_kit.course.grade import _this_python_kernel_manager   # a kernel of this venv's Python

Kernel = _this_python_kernel_manager()

notebook = nbformat.read(sys.argv[1], as_version=4)
notebook.cells.append(nbformat.v4.new_code_cell(
    "import explore_kit\\nfrom explore_kit.store import reference\\n"
    "print('KERNEL', explore_kit.__file__, reference.RESULTS_DIR, reference.has_reference())"))
NotebookClient(notebook, timeout=600, kernel_manager_class=Kernel,
               resources={"metadata": {"path": sys.argv[2]}}).execute()
nbformat.write(notebook, sys.argv[3])
"""


def run(args: list, cwd: Path, **env) -> str:
    """`args` in `cwd` with PATH, a HOME of its own and `env` only (no EXPLORE_KIT_RESULTS); its stdout."""
    home = Path(cwd).parent / "home"
    home.mkdir(exist_ok=True)
    done = subprocess.run([str(a) for a in args], cwd=cwd, capture_output=True, text=True, timeout=600,
                          env={"PATH": os.environ["PATH"], "HOME": str(home), "PIP_CONFIG_FILE": os.devnull,
                               "PIP_NO_INDEX": "1", "PIP_DISABLE_PIP_VERSION_CHECK": "1", **env})
    assert done.returncode == 0, f"{args}:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    return done.stdout


def package_source(into: Path) -> Path:
    """A copy of what the kit's wheel is built from, so that the build leaves nothing in the checkout."""
    for name in ("explore_kit", "maps"):
        shutil.copytree(ROOT / name, into / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, into / name)
    return into


def test_the_handout_runs_from_an_installed_wheel_outside_the_checkout(tmp_path):
    wheels = tmp_path / "wheels"
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--progress-bar", "off",
         "-w", wheels, package_source(tmp_path / "src")], cwd=tmp_path)
    wheel = next(wheels.glob("explore_kit-*.whl"))
    venv.EnvBuilder(with_pip=False).create(tmp_path / "venv")
    python = tmp_path / "venv" / "bin" / "python"
    run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", wheel], cwd=tmp_path)
    site = Path(run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=tmp_path).strip())
    (site / "zz_lent_dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")

    out = tmp_path / "class" / "handout"
    run([tmp_path / "venv" / "bin" / "explore-kit", "handout", "--source", ROOT, "--out", out], cwd=tmp_path)
    assert not out.is_relative_to(ROOT) and answers_in(out) == []
    run([python, "-c", RUN_NOTEBOOK, out / "06_generalization.ipynb", out, tmp_path / "06_run.ipynb"],
        cwd=out, EXPLORE_KIT_QUICK="1", EXPLORE_KIT_NO_VIEWER="1")
    cells = json.loads((tmp_path / "06_run.ipynb").read_text())["cells"]
    printed = "\n".join("".join(o.get("text", "")) for c in cells if c["cell_type"] == "code" for o in c["outputs"])
    kernel = next(line.split() for line in printed.split("\n") if line.startswith("KERNEL "))
    assert kernel[1].startswith(str(site)), f"the kernel imported {kernel[1]}, not the installed wheel in {site}"
    assert kernel[2:] == [str(out.resolve() / "results"), "True"], kernel
    assert "mode: reference run" in printed and "No reference run" not in printed
    errors = [o["ename"] for c in cells if c["cell_type"] == "code" for o in c["outputs"] if o["output_type"] == "error"]
    assert errors == []
