"""The commands about the two worlds and the maps they run on: `sim-to-sim`, `worlds-agree`
and `generate-map` (registered on explore-kit's parser by `add_parsers`)."""

from __future__ import annotations

from explore_kit import cli_arguments as arguments


def _cmd_sim_to_sim(args) -> int:
    from explore_kit.experiments.sim_to_sim import markdown, sim_to_sim, write_sim_to_sim

    result = sim_to_sim(args.twin, args.pybullet, args.seeds, args.maps)
    print(markdown(result))
    if args.out:
        write_sim_to_sim(args.out, result)
        print(f"sim_to_sim.md and sim_to_sim.json in {args.out}")
    return 0


def _cmd_worlds_agree(args) -> int:
    from explore_kit.evaluate import worlds_agree as agree

    policies = {**agree.baseline_policies(args.baselines),
                **(agree.reproduction_policies(args.runs) if args.runs else {})}
    rows = agree.worlds_agree(policies, args.maps, args.starts, jobs=args.jobs)
    print(agree.markdown(rows))
    if args.out:
        agree.write_worlds_agree(args.out, rows)
        print(f"worlds_agree.md and worlds_agree.json in {args.out}")
    return 0


def _cmd_generate_map(args) -> int:
    """One generated map (explore_kit.world.generate) written as the kit's YAML."""
    from explore_kit.world.generate import generate, parse_size
    from explore_kit.world.map_files import write_map_yaml

    occ = generate(args.seed, size_m=None if args.size is None else parse_size(args.size))
    print(f"wrote {write_map_yaml(occ, args.out, overwrite=args.overwrite)}: {occ.description}")
    return 0


def add_parsers(sub, test_maps, baseline_names) -> None:
    """Register the three commands on `sub` (the parser's subparsers), with the kit's test maps
    and baseline names as defaults."""
    s2s = sub.add_parser("sim-to-sim", help="two reproductions, trained in the twin and in pybullet, tested alike")
    s2s.add_argument("--twin", required=True, help="the reproduction trained in the twin")
    s2s.add_argument("--pybullet", required=True, help="the one trained in pybullet")
    s2s.add_argument("--seeds", type=arguments.seeds, default=list(range(10)), help="default 0-9")
    s2s.add_argument("--maps", type=arguments.names, default=list(test_maps))
    s2s.add_argument("--out", help="folder for sim_to_sim.md and .json")
    s2s.set_defaults(func=_cmd_sim_to_sim)

    agr = sub.add_parser("worlds-agree", help="policies from the fixed starts in pybullet and the twin")
    agr.add_argument("--maps", type=arguments.names, default=["map1", "map2", "real/tb3_sandbox", "real/depot"])
    agr.add_argument("--starts", type=arguments.positive_int, default=50, help="starts per map (default 50)")
    agr.add_argument("--baselines", type=arguments.names, default=list(baseline_names))
    agr.add_argument("--runs", help="a reproduction whose seed-0 policies run too (best.pt, best_paper.pt)")
    agr.add_argument("--jobs", type=arguments.positive_int, help="parallel processes (default: one per core)")
    agr.add_argument("--out", help="folder for worlds_agree.md and .json")
    agr.set_defaults(func=_cmd_worlds_agree)

    gen = sub.add_parser("generate-map", help="a seeded training map (rooms, corridors, doors, clutter) as YAML")
    gen.add_argument("--seed", type=arguments.seed, required=True, help="train 0-999999, validation 1000000-1999999, "
                     "test from 2000000 (explore_kit.world.generate)")
    gen.add_argument("--out", required=True, help="the map file, NAME.yaml (load_map reads it)")
    gen.add_argument("--size", metavar="WxH", help="width x height [m], e.g. 12x10 (default: drawn from the seed)")
    gen.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    gen.set_defaults(func=_cmd_generate_map)
