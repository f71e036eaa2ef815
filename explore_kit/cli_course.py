"""The commands for running a course: `wheelhouse`, the offline install an instructor carries
to a room with bad Wi-Fi (registered on explore-kit's parser by `add_parsers`)."""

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


def add_parsers(sub) -> None:
    """Register `wheelhouse` on `sub` (the parser's subparsers)."""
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
