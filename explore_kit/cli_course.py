"""The commands for running a course: `wheelhouse`, the offline install an instructor carries
to a room with bad Wi-Fi, and `handout`, the folder students get (registered on explore-kit's
parser by `add_parsers`)."""

from __future__ import annotations


def _cmd_wheelhouse(args) -> int:
    from explore_kit.course.wheelhouse import build_wheelhouse, this_platform

    made = build_wheelhouse(args.platform or this_platform(), args.out,
                            python_version=args.python_version, with_dependencies=not args.kit_only,
                            allow_cuda=args.allow_cuda)
    print(f"wheelhouse for {made.platform} in {made.out}: {made.count} wheel{'s' if made.count != 1 else ''}, "
          f"{made.size / 1e6:,.0f} MB, {made.seconds:.0f} s; install it with no network: "
          f"python -m pip install --no-index --find-links {made.out} \"explore_kit[lab]\" "
          f"(README.txt there says more)")
    if made.cuda:
        print(f"note: {len(made.cuda)} CUDA wheels came with torch ({', '.join(made.cuda[:3])}, ...): "
              "a lab needs torch's CPU build, see docs/install.md")
    return 0


def _cmd_handout(args) -> int:
    from explore_kit.course.handout import write_handout

    made = write_handout(args.out, source=args.source)
    print(f"handout in {made.out}: {len(made.notebooks)} student notebooks, README.md (the students' "
          f"part of LAB.md), GLOSSARY.md, results/ ({made.results_files} files, "
          f"{made.results_bytes / 1e6:.1f} MB); open it with: cd {made.out} && "
          f"EXPLORE_KIT_QUICK=1 jupyter lab")
    return 0


def add_parsers(sub) -> None:
    """Register `wheelhouse` and `handout` on `sub` (the parser's subparsers)."""
    about = ("every wheel a lab install needs on one platform, in one folder, to install with no "
             "network (pip install --no-index --find-links DIR)")
    wh = sub.add_parser("wheelhouse", help=about, description=about)
    wh.add_argument("--platform", metavar="TAG", help="a wheel platform tag: manylinux_2_28_x86_64, "
                    "manylinux_2_28_aarch64, macosx_14_0_arm64, win_amd64 (default: this machine's)")
    wh.add_argument("--out", required=True, help="a new or empty folder for the wheels")
    wh.add_argument("--python-version", metavar="X.Y", help="the students' Python (default: this one's)")
    wh.add_argument("--kit-only", action="store_true", help="only the kit's own wheel, no dependencies")
    wh.add_argument("--allow-cuda", action="store_true", help="take torch's CUDA build where pip finds "
                    "no CPU one (refused by default)")
    wh.set_defaults(func=_cmd_wheelhouse)

    about = ("what students get, in one folder: the student notebooks (answers removed), the results "
             "they read, the glossary and the students' part of LAB.md; it runs after a plain pip install")
    ho = sub.add_parser("handout", help=about, description=about)
    ho.add_argument("--out", required=True, help="a new or empty folder for the handout")
    ho.add_argument("--source", help="the kit's repository to make it from (default: the checkout this "
                    "kit runs from, else the working directory)")
    ho.set_defaults(func=_cmd_handout)
