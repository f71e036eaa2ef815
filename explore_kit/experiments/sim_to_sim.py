"""Sim to sim: does the world a policy trained in change what it explores?

Two reproductions of the paper's protocol with the same seeds, one trained in pybullet and
one in the twin (`reproduce --train-sim twin`), both tested in the same world (pybullet) from
the same fixed starts. For each reward, each selection (`best.pt`, chosen on the validation
starts, and `best_paper.pt`, the paper's longest episode) and each test map, the difference of
mean explored area [m²] (twin-trained - pybullet-trained) with the kit's interval: seeds
resampled on each side, starts resampled once for both (`intervals.two_way_difference_ci`),
95 % percentile bootstrap. A row is "decided" when its interval excludes 0.

    result = sim_to_sim("results", "results/trained_in_pybullet", seeds=range(10))
    print(markdown(result))

`explore-kit sim-to-sim --twin DIR --pybullet DIR --out DIR` writes sim_to_sim.md/.json.
"""

from __future__ import annotations

import json
from pathlib import Path

from explore_kit.evaluate.intervals import decided, two_way_difference_ci
from explore_kit.experiments.reproduce import TEST_MAPS, kit_outcomes

POLICIES = ("curiosity", "extrinsic", "curiosity (paper pick)", "extrinsic (paper pick)")
"""The learned policies of a reproduction, as `reproduce.kit_policies` labels them."""


def _manifest(folder: Path) -> dict:
    path = folder / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"'{folder}' holds no manifest.json: it is not a finished "
                                f"reproduction (explore-kit reproduce --out {folder}).")
    return json.loads(path.read_text())


def sim_to_sim(trained_in_twin, trained_in_pybullet, seeds, maps=TEST_MAPS) -> dict:
    """The comparison of two reproductions (folders as `reproduce` writes them), read from
    their test files, nothing run. Returns {"rows": [...], "decided": bool (any row),
    "worlds": each side's training and test world and commit, from its manifest}.
    ValueError in one sentence if the two were not tested in the same world."""
    folders = {"twin": Path(trained_in_twin), "pybullet": Path(trained_in_pybullet)}
    manifests = {side: _manifest(folder) for side, folder in folders.items()}
    worlds = {side: {"train_sim": m["config"]["env"].get("sim", "pybullet"),
                     "test_sim": m.get("test_sim", m["config"]["env"].get("sim", "pybullet")),
                     "commit": m["commit"], "folder": str(folders[side])}
              for side, m in manifests.items()}
    if worlds["twin"]["test_sim"] != worlds["pybullet"]["test_sim"]:
        raise ValueError(f"The two reproductions were tested in different worlds "
                         f"({worlds['twin']['test_sim']} and {worlds['pybullet']['test_sim']}): "
                         f"sim to sim compares policies tested in the same one.")
    seeds, maps = list(seeds), list(maps)
    outcomes = {side: kit_outcomes(folder, seeds, maps, baselines=())[1]
                for side, folder in folders.items()}
    rows = []
    for map_name in maps:
        for label in POLICIES:
            twin = outcomes["twin"][(label, map_name)]
            pyb = outcomes["pybullet"][(label, map_name)]
            diff, low, high = two_way_difference_ci(twin.explored_m2, pyb.explored_m2)
            rows.append({
                "map": str(map_name), "policy": label, "seeds": len(seeds),
                "starts": int(twin.explored_m2.shape[1]),
                "twin_trained_m2": float(twin.explored_m2.mean()),
                "pybullet_trained_m2": float(pyb.explored_m2.mean()),
                "diff_m2": diff, "diff_ci_low": low, "diff_ci_high": high,
                "relative": diff / float(pyb.explored_m2.mean()),
                "decided": decided(low, high, int(twin.explored_m2.shape[1])),
                "twin_trained_steps": float(twin.steps.mean()),
                "pybullet_trained_steps": float(pyb.steps.mean()),
                "twin_trained_collisions": int(twin.collided.sum()),
                "pybullet_trained_collisions": int(pyb.collided.sum()),
            })
    return {"rows": rows, "decided": any(r["decided"] for r in rows), "worlds": worlds,
            "seeds": seeds}


def markdown(result: dict) -> str:
    """The table: one line per map and policy, then the verdict in one sentence."""
    test_sim = result["worlds"]["twin"]["test_sim"]
    lines = [f"Tested in {test_sim}, {len(result['seeds'])} seeds per side, the fixed starts of "
             f"each map; difference = trained in the twin - trained in pybullet, 95 % bootstrap "
             f"interval over seeds and starts.", "",
             "| map | policy | trained in twin, m² | trained in pybullet, m² | difference m² [95 % CI] "
             "| mean steps twin / pybullet | collisions twin / pybullet | verdict |",
             "|---|---|---|---|---|---|---|---|"]
    for r in result["rows"]:
        episodes = r["seeds"] * r["starts"]
        lines.append(
            f"| {r['map']} | {r['policy']} | {r['twin_trained_m2']:.1f} | "
            f"{r['pybullet_trained_m2']:.1f} | {r['diff_m2']:+.1f} [{r['diff_ci_low']:+.1f}, "
            f"{r['diff_ci_high']:+.1f}] | {r['twin_trained_steps']:.0f} / "
            f"{r['pybullet_trained_steps']:.0f} | {r['twin_trained_collisions']} / "
            f"{r['pybullet_trained_collisions']} of {episodes} | "
            f"{'decided' if r['decided'] else 'not decided'} |")
    lines += ["", verdict(result)]
    return "\n".join(lines)


def verdict(result: dict) -> str:
    """One sentence: is any difference between the training worlds decided?"""
    decided_rows = [f"{r['policy']} on {r['map']}" for r in result["rows"] if r["decided"]]
    if not decided_rows:
        return (f"No difference is decided in any of the {len(result['rows'])} rows: "
                f"training in the twin is not shown to change what the policies explore.")
    return (f"Decided in {len(decided_rows)} of {len(result['rows'])} rows "
            f"({', '.join(decided_rows)}): the training world changes what those policies explore.")


def write_sim_to_sim(out_dir, result: dict) -> list[Path]:
    """sim_to_sim.md and sim_to_sim.json in out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md, js = out / "sim_to_sim.md", out / "sim_to_sim.json"
    md.write_text("# Sim to sim\n\n" + markdown(result) + "\n")
    js.write_text(json.dumps(result, indent=2) + "\n")
    return [md, js]
