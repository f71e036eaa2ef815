"""A over B across the maps of one compare report: the mean over maps of the per-map
difference of mean explored m², its 95 % bootstrap interval over maps (intervals.mean_ci), the
maps where A leads, and the per-map verdicts (after Holm) counted.

    python scripts/over_maps.py results/explorer/heldout/compare.json explorer reflex
"""

import json
import sys

import numpy as np

from explore_kit.evaluate.compare import verdict
from explore_kit.evaluate.intervals import mean_ci


def over_maps(report: dict, a: str, b: str) -> dict:
    rows = {(r["map"], r["policy"]): r for r in report["rows"]}
    maps = sorted({m for m, p in rows if p == a} & {m for m, p in rows if p == b})
    diff = np.array([rows[(m, a)]["explored_m2_mean"] - rows[(m, b)]["explored_m2_mean"] for m in maps])
    mean, low, high = mean_ci(diff, seed=0)
    verdicts = [verdict(c) for c in report["comparisons"] if {c["a"], c["b"]} == {a, b}]
    return {"maps": len(maps), "diff_m2": float(mean), "ci_low": float(low), "ci_high": float(high),
            "leads": int((diff > 0).sum()),
            "mean_m2": {p: float(np.mean([rows[(m, p)]["explored_m2_mean"] for m in maps])) for p in (a, b)},
            "collisions": {p: int(sum(rows[(m, p)]["collisions"] for m in maps)) for p in (a, b)},
            "verdicts": {v: verdicts.count(v) for v in sorted(set(verdicts))}}


if __name__ == "__main__":
    path, a, b = sys.argv[1:4]
    print(json.dumps(over_maps(json.loads(open(path).read()), a, b), indent=2))
