"""The coverage bounds of the test maps beside what the policies explored, written to
results/bounds.json and results/bounds.md.

    python scripts/budget_bounds.py [--out results]

For each map of `results/explorer/compare.json` (Map-2 and the real maps): the free area, the
area visible from the reachable space (`coverage_bound`: visible_m2), the area visible with room
to turn (visible_turning_m2_mean), and the bound of a 400-step episode (`budget_bound`: what is
visible from the reachable space within the 19.5 m an episode can drive, mean over the 50
fixed starts, strict and with room to turn), each beside the frontier explorer's, the learned explorer's and the reflex's mean
explored m² from that compare. The JSON file says which commit made it.
"""

import argparse
import json
import subprocess
import time
from pathlib import Path

from explore_kit.world.reachable import coverage_bound, robot_radii_m
from explore_kit.world.step_budget import budget_bound

ROOT = Path(__file__).resolve().parent.parent
POLICIES = ("reflex", "frontier", "explorer")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "results")
    args = parser.parse_args()
    report = json.loads((ROOT / "results" / "explorer" / "compare.json").read_text())
    started = time.perf_counter()
    rows = []
    for entry in report["maps"]:
        name = entry["map"]
        bound, budget = coverage_bound(name), budget_bound(name)
        squeezing = budget_bound(name, robot_radius_m=robot_radii_m()["half_width_m"])   # the strict bound
        explored = {r["policy"]: r["explored_m2_mean"] for r in report["rows"] if r["map"] == name}
        rows.append({"map": name, "free_m2": bound["free_m2"], "visible_m2": bound["visible_m2"],
                     "visible_turning_m2_mean": bound["visible_turning_m2_mean"],
                     "budget_m2_mean": budget["budget_m2_mean"], "budget_m2_min": budget["budget_m2_min"],
                     "budget_squeezing_m2_mean": squeezing["budget_m2_mean"],
                     "drive_budget_m": budget["drive_budget_m"],
                     "explored_m2_mean": {p: round(explored[p], 2) for p in POLICIES if p in explored}})
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                            text=True).stdout.strip()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bounds.json").write_text(json.dumps(
        {"command": "python scripts/budget_bounds.py", "commit": commit, "explored_from": "results/explorer/compare.json",
         "wall_s": round(time.perf_counter() - started, 1), "maps": rows}, indent=1) + "\n")
    lines = ["# Coverage bounds and what the policies explored", "",
             f"`python scripts/budget_bounds.py` at `{commit}`; explored m² (mean over the 50 fixed starts) from "
             "`results/explorer/compare.json`. A 400-step episode drives at most 19.5 m: its bound is the area "
             "visible from the space the robot's centre reaches along a path that long (mean over the starts; "
             "`step_budget.budget_bound`), strict (squeezing through any gap wider than the body) and with room to "
             "turn (never through a gap under 0.59 m); in brackets each policy's share of the latter.", "",
             "| map | free m² | visible from reachable | 400-step bound | visible with room to turn | 400-step bound with room to turn | "
             + " | ".join(POLICIES) + " |", "|---|---|---|---|---|---|" + "---|" * len(POLICIES)]
    for r in rows:
        shares = [f"{r['explored_m2_mean'][p]:.1f} ({r['explored_m2_mean'][p] / r['budget_m2_mean']:.0%})"
                  for p in POLICIES]
        lines.append(f"| {r['map']} | {r['free_m2']:.1f} | {r['visible_m2']:.1f} | {r['budget_squeezing_m2_mean']:.1f} | "
                     f"{r['visible_turning_m2_mean']:.1f} | "
                     f"{r['budget_m2_mean']:.1f} (min {r['budget_m2_min']:.1f}) | " + " | ".join(shares) + " |")
    (args.out / "bounds.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
