"""What students get: `explore-kit handout --out DIR`.

    DIR/README.md          the students' part of LAB.md (between its `student part` markers)
    DIR/GLOSSARY.md        the paper's terms and the kit's
    DIR/NN_*.ipynb         the student edition of every notebook (`course.student_edition`)
    DIR/results/           the part of the reference run the notebooks read (RESULTS_FILES),
                           marked by reference.HANDOUT_MARKER so that the notebooks find it

The source is the instructor's checkout of the kit (its notebooks/, results/, GLOSSARY.md and
LAB.md): the one this kit runs from, else the working directory, else `source`. No answer, no
test, no script and no other part of LAB.md goes into the handout; the solutions stay in the
checkout. The handout runs after a plain `pip install` of the kit, from any folder: a notebook
finds DIR/results from its own folder upward (`reference.find_results_dir`).

It is written into a temporary folder beside DIR and renamed to DIR at the end, so a failure
leaves nothing behind, and a DIR that holds anything is refused before anything is written.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from explore_kit.course.student_edition import write_student_edition
from explore_kit.store.reference import HANDOUT_MARKER

SOURCES = ("notebooks", "results", "GLOSSARY.md", "LAB.md")
"""What a kit repository holds that the handout is made from."""

_CHECKOUT = Path(__file__).resolve().parents[2]   # the repository, when the kit runs from a checkout

STUDENT_START, STUDENT_END = "<!-- student part", "<!-- end student part -->"
"""The markers around the students' part of LAB.md (the start marker's comment may say more)."""

RESULTS_FILES = (
    "manifest.json", "summary.json", "compare.json",   # has_reference(); 00, 05, 06
    "*_seed*/log.csv", "*_seed*/validation.csv", "*_seed*/tests/*",   # 05, 06 (full: all seeds), 07
    "curiosity_seed0/config.json", "curiosity_seed0/last.pt",   # 06
    "curiosity_seed0/best.pt", "extrinsic_seed0/best.pt", "*_seed*/best_paper.pt",   # 00, 05 (full: all), 06
    "baselines/*", "test_map2.rrd",   # 06 (and 00 in full mode)
    "sim_to_sim.md", "worlds_agree.md", "worlds_agree.json", "twin_floor.json",   # 01
    "study/study.json", "study/study_iqm.png",   # 07
    "explorer/compare.json", "explorer/vetoed/compare.json",   # 08
    "explorer/seed0/train.csv", "explorer/seed0/validation.csv",   # 08
)
"""The files of results/ the notebooks read, as globs relative to results/: measured by running
every student and instructor notebook in quick and in full mode against a whole copy of results/
with its file accesses traced (strace), and checked by running them against this subset alone."""


@dataclass(frozen=True)
class Handout:
    """What `write_handout` wrote: the folder, its notebooks, and the results' count and size [bytes]."""

    out: Path
    notebooks: tuple[str, ...]
    results_files: int
    results_bytes: int


def is_kit_repository(folder: Path) -> bool:
    """True if `folder` holds every one of SOURCES."""
    return all((Path(folder) / name).exists() for name in SOURCES)


def find_source(source: Path | None = None) -> Path:
    """`source` if given, else the checkout this kit runs from, else the working directory; a
    ValueError in one sentence if that is not a kit repository."""
    if source is not None:
        if not is_kit_repository(source):
            raise ValueError(f"{source} is not the kit's repository: it lacks "
                             f"{', '.join(n for n in SOURCES if not (Path(source) / n).exists())}")
        return Path(source).resolve()
    for folder in (_CHECKOUT, Path.cwd()):
        if is_kit_repository(folder):
            return folder.resolve()
    raise ValueError("no notebooks, results/, GLOSSARY.md and LAB.md here to make a handout from: "
                     "run it in the kit's repository or pass --source DIR")


def student_part(lab_text: str) -> str:
    """The students' part of LAB.md's text, its headings one level up; ValueError if the markers
    are not there once each, in order."""
    starts = [m.start() for m in re.finditer(re.escape(STUDENT_START), lab_text)]
    ends = [m.start() for m in re.finditer(re.escape(STUDENT_END), lab_text)]
    if len(starts) != 1 or len(ends) != 1 or ends[0] < starts[0]:
        raise ValueError(f"LAB.md must hold the students' part once, between a line starting "
                         f"'{STUDENT_START}' and a line '{STUDENT_END}'")
    part = lab_text[lab_text.index("\n", starts[0]) + 1:ends[0]].strip("\n")
    return re.sub(r"^#(#+ )", r"\1", part, flags=re.M) + "\n"


def results_to_copy(results: Path) -> list[Path]:
    """The files of `results` that RESULTS_FILES names (relative paths, sorted); ValueError in one
    sentence if a pattern matches none."""
    files = set()
    for pattern in RESULTS_FILES:
        found = [p for p in Path(results).glob(pattern) if p.is_file()]
        if not found:
            raise ValueError(f"{results} holds no {pattern}, which the student notebooks read")
        files.update(p.relative_to(results) for p in found)
    return sorted(files)


def check_out(out: Path, source: Path) -> None:
    """ValueError in one sentence if `out` is a file, holds anything, or lies in the source's
    notebooks/ or results/."""
    out = Path(out)
    if out.is_file():
        raise ValueError(f"--out {out} is a file, not a folder for the handout")
    if out.is_dir() and any(out.iterdir()):
        raise ValueError(f"--out {out} is not empty: give a new or empty folder (nothing was written)")
    for name in ("notebooks", "results"):
        if out.resolve().is_relative_to((source / name).resolve()):
            raise ValueError(f"--out {out} lies inside the source's {name}/: give a folder outside it")


def source_commit(source: Path) -> str | None:
    """The git commit of `source`, or None where it is not a git checkout (or git is missing)."""
    try:
        done = subprocess.run(["git", "-C", str(source), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout.strip() if done.returncode == 0 else None


def copy_results(results: Path, target: Path, source: Path) -> tuple[int, int]:
    """Copy RESULTS_FILES from `results` into `target` and write the marker; (files, bytes)."""
    files = results_to_copy(results)
    for rel in files:
        (target / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(results / rel, target / rel)
    size = sum((target / rel).stat().st_size for rel in files)
    marker = {"what": "the part of the kit's reference run (results/) that the handout's notebooks read",
              "made_by": "explore-kit handout", "source_commit": source_commit(source),
              "files": [rel.as_posix() for rel in files], "bytes": size}
    (target / HANDOUT_MARKER).write_text(json.dumps(marker, indent=1) + "\n", encoding="utf-8")
    return len(files), size


def fill(folder: Path, source: Path) -> Handout:
    """Write the handout's contents from `source` into the (empty) `folder`."""
    readme = student_part((source / "LAB.md").read_text(encoding="utf-8"))
    written = write_student_edition(source / "notebooks", folder)
    (folder / "README.md").write_text(readme, encoding="utf-8")
    shutil.copy2(source / "GLOSSARY.md", folder / "GLOSSARY.md")
    count, size = copy_results(source / "results", folder / "results", source)
    return Handout(folder, tuple(path.name for path, _, _ in written), count, size)


def write_handout(out: Path, source: Path | None = None) -> Handout:
    """Write the handout into the new or empty folder `out` (see the module's docstring) from
    `source` (default: see `find_source`). Bad input is a ValueError in one sentence: a bad
    `out` or `source` before anything is written, a bad LAB.md, notebook or results/ before the
    partial folder is renamed to `out`, so that `out` is left as it was."""
    source = find_source(source)
    out = Path(out)
    check_out(out, source)
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    partial.chmod(0o777 & ~umask)   # mkdtemp's folder is private (0700); a handout is to be shared
    try:
        made = fill(partial, source)
        if out.is_dir():
            out.rmdir()   # empty (checked): replaced by the finished handout
        os.replace(partial, out)
    finally:
        shutil.rmtree(partial, ignore_errors=True)
    return Handout(out, made.notebooks, made.results_files, made.results_bytes)
