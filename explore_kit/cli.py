"""`explore-kit`: the kit's command line (train, evaluate, reproduce, bench, demo)."""

from __future__ import annotations

import argparse
import sys


def _cmd_bench(args) -> int:
    from . import bench

    bench.main(json_path=args.json, quick=args.quick)
    return 0


def _cmd_demo(args) -> int:
    """Drive the robot with random actions on a map and print what it explored."""
    import numpy as np

    from .env import ExploreEnv

    env = ExploreEnv(args.map)
    rng = np.random.default_rng(args.seed)
    for episode in range(args.episodes):
        _, info = env.reset(seed=args.seed + episode)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(int(rng.integers(3)))
            done = terminated or truncated
        end = "collided" if info["collided"] else "time limit"
        print(f"episode {episode}: {info['step']:3d} steps ({end}), explored "
              f"{info['coverage_m2']:5.1f} m² = {100 * info['coverage']:4.1f} % of {env.map.name}")
    env.close()
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="explore-kit", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    bench = sub.add_parser("bench", help="measure speeds as ratios in one run")
    bench.add_argument("--json", metavar="PATH", help="also write the results as JSON here")
    bench.add_argument("--quick", action="store_true", help="fewer steps (a smoke test)")
    bench.set_defaults(func=_cmd_bench)

    demo = sub.add_parser("demo", help="random driving on a map, printing the explored area")
    demo.add_argument("--map", default="map1", help="built-in map name or YAML path")
    demo.add_argument("--episodes", type=_positive_int, default=3)
    demo.add_argument("--seed", type=int, default=0)
    demo.set_defaults(func=_cmd_demo)
    return parser


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (FileNotFoundError, ValueError) as err:
        print(f"explore-kit {args.command}: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
