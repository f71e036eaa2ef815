"""The frontier explorer against the reflex on generated held-out maps, in both worlds.

    .venv/bin/python scripts/frontier_on_generated.py --out results   # frontier_generated.md/.json

20 maps of world.generate's test seeds (evaluate.generated_maps.TEST_MAP_SEEDS), 5 fixed starts
each, the frontier explorer, the reflex and the wall follower, in the twin and (where pybullet
imports) in pybullet; per world, the lead of the frontier explorer over each reflex-like
baseline averaged over maps with its 95 % interval over maps, and the maps it leads on.
About 5 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from explore_kit.config import pybullet_imports
from explore_kit.evaluate.generated_maps import TEST_MAP_SEEDS, markdown, paired_over_maps, run_on_generated
from explore_kit.store.manifest import git_commit

POLICIES = ("frontier", "reflex", "wall")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder for frontier_generated.md and .json")
    parser.add_argument("--maps", type=int, default=20, help="how many test seeds (default 20)")
    parser.add_argument("--starts", type=int, default=5, help="starts per map (default 5)")
    args = parser.parse_args()
    commit, dirty = git_commit()
    command = "python scripts/frontier_on_generated.py " + " ".join(sys.argv[1:])
    report = {"command": command, "commit": commit, "uncommitted_changes": dirty,
              "map_seeds": list(TEST_MAP_SEEDS[:args.maps]), "starts": args.starts, "worlds": {}}
    lines = ["# The frontier explorer on generated held-out maps", "",
             f"Made by `{command}` at {commit}{' (uncommitted changes)' if dirty else ''}: "
             f"{args.maps} maps of `world.generate`'s test seeds ({TEST_MAP_SEEDS[0]} on), "
             f"{args.starts} fixed starts each (`make_start_set`, seed 7), 400 steps at most.", ""]
    for sim in ("twin", "pybullet"):
        if sim == "pybullet" and not pybullet_imports():
            continue
        rows = run_on_generated(POLICIES, TEST_MAP_SEEDS[:args.maps], args.starts, sim=sim)
        leads = {other: paired_over_maps(rows, "frontier", other) for other in POLICIES[1:]}
        collisions = {p: sum(bool(r["collided"]) for r in rows if r["policy"] == p) for p in POLICIES}
        report["worlds"][sim] = {"rows": rows, "leads": leads, "collisions": collisions}
        lines += [f"## In {sim}", ""]
        for other, lead in leads.items():
            lines.append(f"- frontier − {other}, mean over maps: {lead['diff']:+.1f} m² "
                         f"[{lead['ci_low']:+.1f}, {lead['ci_high']:+.1f}]; the frontier explorer "
                         f"leads on {lead['wins']} of {lead['maps']} maps.")
        episodes = args.maps * args.starts
        lines += ["- collisions: " + ", ".join(f"{p} {collisions[p]} of {episodes}" for p in POLICIES),
                  "", markdown(rows), ""]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "frontier_generated.json").write_text(json.dumps(report, indent=1) + "\n")
    (out / "frontier_generated.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
