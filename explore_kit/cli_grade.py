"""The command that grades a class's notebooks: `explore-kit grade SUBMISSIONS --out grades.csv`
(registered on explore-kit's parser by `add_parsers`; the grading is explore_kit.course.grade)."""

from __future__ import annotations

import sys

from explore_kit import cli_arguments as arguments


def _cmd_grade(args) -> int:
    from explore_kit.course import grade

    def progress(student, path, seconds):
        print(f"graded {student}: {path.name} ({seconds:.0f} s)", file=sys.stderr)

    rows = grade.grade(args.submissions, quick=not args.full, timeout=args.timeout, progress=progress)
    grade.write_csv(rows, args.out)
    for student, (score, most) in grade.totals(rows).items():
        print(f"{student}: {score} of {most}")
    print(f"{len(rows)} rows in {args.out}")
    return 0


def add_parsers(sub) -> None:
    """Register `grade` on `sub` (the parser's subparsers)."""
    g = sub.add_parser("grade", help="run submitted notebooks headless; one CSV row per student and exercise")
    g.add_argument("submissions", help="a notebook, a folder of notebooks (one per student) or of student folders")
    g.add_argument("--out", required=True, help="the CSV to write, e.g. grades.csv")
    g.add_argument("--full", action="store_true", help="run in full mode (default: quick mode, EXPLORE_KIT_QUICK=1)")
    g.add_argument("--timeout", type=arguments.positive_int, default=600, help="seconds per cell (default 600)")
    g.set_defaults(func=_cmd_grade)
