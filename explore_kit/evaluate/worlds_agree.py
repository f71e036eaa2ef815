"""Do the two worlds measure the same? A policy from a map's fixed test starts in pybullet and
in the twin, and what the kit reads off its episodes in each: explored area [m²], steps and
collisions.

Two engines cannot be asked to agree episode by episode (the pybullet robot's inertia and
rocking are left out of the twin, so paths drift apart over hundreds of steps; world/twin).
What must agree is what the kit measures: for each measure the paired difference twin -
pybullet over the starts, with a 95 % percentile-bootstrap interval (`intervals.difference_ci`,
paired by start), and the two worlds agree on it when the interval holds 0 or the difference
is under `RELATIVE_TOLERANCE` of the pybullet mean.

    rows = worlds_agree({"reflex": ("baseline", "reflex")}, ["map2"], n_starts=50)
    print(markdown(rows))

`explore-kit worlds-agree` runs the baselines and the learned policies of a reproduction on
every map and writes worlds_agree.md/.json.
"""

from __future__ import annotations

import json
import multiprocessing as mp
from dataclasses import replace
from pathlib import Path

import numpy as np

from explore_kit.config import EnvConfig, default_jobs
from explore_kit.evaluate.baselines import make_baseline
from explore_kit.evaluate.intervals import difference_ci
from explore_kit.evaluate.protocol import run_on_starts
from explore_kit.learn.policies import load_q_policy
from explore_kit.store.manifest import cpu_platform, git_commit, invocation_command, package_versions
from explore_kit.world.starts import load_start_set

RELATIVE_TOLERANCE = 0.05
"""A difference under this share of the pybullet mean counts as agreement (the issue's 5 %)."""
MEASURES = ("explored_m2", "steps", "collided")
"""Per-episode measures compared: explored area [m²], episode steps, 1 if the episode collided."""
MAPS = ("map1", "map2", "real/tb3_sandbox", "real/depot")
"""The maps both worlds are compared on: the paper's two and both real maps."""


def make_policy(spec: tuple, config: EnvConfig):
    """A new policy from its spec: ("baseline", name) or ("learned", path of a .pt file)."""
    kind, what = spec
    if kind == "baseline":
        return make_baseline(what, config)
    return load_q_policy(what, n_beams=config.n_beams, name=Path(what).stem)


def episodes_in_both(spec: tuple, map_name, n_starts: int,
                     config: EnvConfig | None = None) -> dict[str, list[dict]]:
    """{"pybullet": rows, "twin": rows}: the policy `spec` (see `make_policy`) from the first
    n_starts poses of the map's fixed test start set in each world, the same policy seeds;
    each row holds the episode's `MEASURES`."""
    config = config if config is not None else EnvConfig()
    starts = load_start_set(map_name, "test", config)[:n_starts]
    out = {}
    for sim in ("pybullet", "twin"):
        world = replace(config, sim=sim)
        results = run_on_starts(make_policy(spec, world), map_name, starts, world)
        out[sim] = [{m: r.row[m] for m in MEASURES} for r in results]
    return out


def _task(task) -> dict:
    label, spec, map_name, n_starts, config = task
    both = episodes_in_both(spec, map_name, n_starts, config)
    return {"map": str(map_name), "policy": label, "starts": len(both["twin"]),
            **{m: agreement(both, m) for m in MEASURES}, "episodes": both}


def agreement(rows: dict[str, list[dict]], measure: str) -> dict:
    """The paired difference (twin - pybullet) of one measure with its interval and verdict."""
    pyb = np.array([r[measure] for r in rows["pybullet"]], dtype=float)
    twin = np.array([r[measure] for r in rows["twin"]], dtype=float)
    diff, low, high = difference_ci(twin, pyb, paired=True)
    relative = abs(diff) / abs(pyb.mean()) if pyb.mean() != 0 else (0.0 if diff == 0 else np.inf)
    return {"pybullet": float(pyb.mean()), "twin": float(twin.mean()), "diff": diff,
            "ci_low": low, "ci_high": high, "relative": float(relative),
            "agree": bool(low <= 0.0 <= high or relative < RELATIVE_TOLERANCE)}


def worlds_agree(policies: dict[str, tuple], maps=MAPS, n_starts: int = 50,
                 config: EnvConfig | None = None, jobs: int | None = None) -> list[dict]:
    """One row per map and policy (label -> spec, see `make_policy`): {"map", "policy",
    "starts", measure: agreement(...) for each of MEASURES, "episodes": both worlds' rows},
    the pairs run in `jobs` processes (default one per core)."""
    config = config if config is not None else EnvConfig()
    tasks = [(label, spec, m, n_starts, config) for m in maps for label, spec in policies.items()]
    jobs = min(jobs or default_jobs(), len(tasks))
    if jobs <= 1:
        return [_task(t) for t in tasks]
    with mp.get_context("spawn").Pool(jobs) as pool:
        return pool.map(_task, tasks, chunksize=1)


def reproduction_policies(folder, seed: int = 0) -> dict[str, tuple]:
    """The learned policies of one seed of a reproduction (`reproduce` writes them): each
    reward's validation pick (best.pt) and the paper's pick (best_paper.pt)."""
    folder = Path(folder)
    return {f"{reward}{suffix} seed {seed}": ("learned", str(folder / f"{reward}_seed{seed}" / file))
            for reward in ("curiosity", "extrinsic")
            for file, suffix in (("best.pt", ""), ("best_paper.pt", " (paper pick)"))}


def baseline_policies(names) -> dict[str, tuple]:
    """The baselines `names` as policy specs."""
    return {name: ("baseline", name) for name in names}


def markdown(rows: list[dict]) -> str:
    """The table: per map and policy, each measure in both worlds and the difference's interval."""
    def cell(a: dict, digits: int) -> str:
        mark = "" if a["agree"] else " **differ**"
        return (f"{a['pybullet']:.{digits}f} / {a['twin']:.{digits}f} ({a['diff']:+.{digits}f} "
                f"[{a['ci_low']:+.{digits}f}, {a['ci_high']:+.{digits}f}]){mark}")

    lines = ["| map | policy | starts | explored m² pybullet / twin (difference [95 % CI]) "
             "| steps | collided share |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['map']} | {r['policy']} | {r['starts']} | {cell(r['explored_m2'], 2)} | "
                     f"{cell(r['steps'], 1)} | {cell(r['collided'], 2)} |")
    agreeing = sum(all(r[m]["agree"] for m in MEASURES) for r in rows)
    lines += ["", f"{agreeing} of {len(rows)} rows agree on all three measures (interval holds 0, "
                  f"or the difference is under {RELATIVE_TOLERANCE:.0%} of the pybullet mean)."]
    return "\n".join(lines)


def write_worlds_agree(out_dir, rows: list[dict]) -> list[Path]:
    """worlds_agree.md and worlds_agree.json in out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md, js = out / "worlds_agree.md", out / "worlds_agree.json"
    md.write_text("# The two worlds measure the same\n\n" + markdown(rows) + "\n")
    commit, uncommitted = git_commit()
    js.write_text(json.dumps({"command": invocation_command(), "commit": commit,
                              "uncommitted_changes": uncommitted, "versions": package_versions(),
                              "cpu": cpu_platform(), "rows": rows}, indent=2) + "\n")
    return [md, js]
