"""Write the student edition of the notebooks: the answers removed, the checks kept.

    python scripts/student_edition.py [--out runs/student] [--src notebooks]

A thin wrapper of `explore_kit.course.student_edition` (which says what is removed): the
notebooks and the glossary beside them, nothing else. `make student` runs this script;
`explore-kit handout --out DIR` writes the whole handout (with the results the notebooks read).
The student edition must pass nbval in quick mode:
EXPLORE_KIT_QUICK=1 python -m pytest --nbval-lax runs/student
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from explore_kit.course.student_edition import (  # noqa: F401  (the names tests import from here)
    BEGIN, DETAILS, END, leftover_answers, strip_code, strip_markdown, student_notebook,
    write_student_edition)

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--src", type=Path, default=ROOT / "notebooks")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "student")
    args = parser.parse_args(argv)
    try:
        written = write_student_edition(args.src, args.out)
    except ValueError as error:
        print(error, file=sys.stderr)
        return 2
    for target, kept, removed in written:
        print(f"{target}: {kept} cells ({removed} answer cells removed)")
    glossary = ROOT / "GLOSSARY.md"
    if glossary.is_file():
        (args.out / "GLOSSARY.md").write_text(glossary.read_text())
    print(f"Student edition in {args.out}. Check it: EXPLORE_KIT_QUICK=1 python -m pytest --nbval-lax {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
