"""The learned explorer's command, `train-explorer` (registered on explore-kit's parser by
`add_parsers`); its test is `explore-kit compare --policies ...,FOLDER`."""

from __future__ import annotations

from explore_kit import cli_arguments as arguments


def _cmd_train_explorer(args) -> int:
    from explore_kit.experiments.explorer import train_seeds
    from explore_kit.store.manifest import invocation_command

    record = train_seeds(args.seeds, args.out, args.steps, args.resume, command=invocation_command())
    for name, run in record["runs"].items():
        print(f"{name}: {run['env_steps']:,} env steps in {run['train_wall_s'] / 60:.1f} min "
              f"({run['steps_per_s']:,.0f} steps/s)")
    print(f"runs in {args.out}; test them: explore-kit compare --policies reflex,frontier,{args.out} "
          f"--maps map2 --episodes 50")
    return 0


def add_parsers(sub) -> None:
    """Register `train-explorer` on `sub` (the parser's subparsers)."""
    exp = sub.add_parser("train-explorer", help="PPO on many generated maps in the twin: the learned explorer")
    exp.add_argument("--seeds", type=arguments.seeds, default=[0], help="e.g. 0 or 0-4 (default 0)")
    exp.add_argument("--steps", type=arguments.positive_int, default=5_000_000,
                     help="env steps per run, all robots together (default 5,000,000)")
    exp.add_argument("--out", required=True, help="folder of the runs (one seed<N>/ each)")
    exp.add_argument("--resume", action="store_true", help="continue killed runs from their checkpoints")
    exp.set_defaults(func=_cmd_train_explorer)
