import json
from dataclasses import replace

import pytest

from explore_kit.config import EnvConfig, quick
from explore_kit.evaluate.protocol import load_results
from explore_kit.experiments.reproduce import reproduce, summary_table
from explore_kit.store.layout import baseline_results_file, run_dir, selection_results_file
from explore_kit.world.starts import load_start_set


def tiny(episodes=3):
    return replace(quick(), episodes=episodes, eval_episodes=2, env=EnvConfig(max_steps=25))


def test_reproduce_reports_both_protocols_and_refuses_to_overwrite(tmp_path):
    out = tmp_path / "rep"
    maps = ("map2", "real/tb3_sandbox")
    summary = reproduce(out, seeds=(0, 1), config=tiny(), jobs=1, progress=False, maps=maps,
                        baselines=("spin",))
    # Both selections of every run, and the baseline, were tested from the same fixed starts.
    for map_name in maps:
        starts = load_start_set(map_name)[:2]
        for reward in ("curiosity", "extrinsic"):
            for seed in (0, 1):
                for selection in ("validation", "paper"):
                    rows, curves = load_results(selection_results_file(run_dir(out, reward, seed), selection, map_name))
                    assert [r["start"] for r in rows] == [0, 1] and curves.shape == (2, 26)
        rows, _ = load_results(baseline_results_file(out, "spin", map_name))
        assert [r["steps"] for r in rows] == [25, 25] and len(starts) == 2
    # The paper's protocol: its table reads the paper-picked policies' Map-2 steps.
    paper_steps = [[r["steps"] for r in load_results(selection_results_file(run_dir(out, "curiosity", s), "paper", "map2"))[0]]
                   for s in (0, 1)]
    assert summary["curiosity"]["test_max_steps"]["per_seed"] == [max(s) for s in paper_steps]
    assert "| test: max episode steps (Map-2) |" in summary_table(summary)
    # The kit's protocol: one row per map and policy, the bound beside it.
    kit = json.loads((out / "compare.json").read_text())
    labels = {r["policy"] for r in kit["rows"]}
    assert labels == {"spin", "curiosity", "extrinsic", "curiosity (paper pick)", "extrinsic (paper pick)"}
    assert len(kit["rows"]) == 2 * len(labels) and all(m["reachable_m2"] > 0 for m in kit["maps"])
    assert next(r for r in kit["rows"] if r["policy"] == "curiosity")["runs"] == 2
    md = (out / "summary.md").read_text()
    assert "## The paper's protocol" in md and "## The kit's protocol" in md
    for name in ["summary.json", "manifest.json", "coverage_map2.png", "bars_real-tb3_sandbox.png"] + [
            f"fig{i}.png" for i in range(1, 8)]:
        assert (out / name).is_file(), name
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seeds"] == [0, 1] and manifest["versions"]["torch"]
    with pytest.raises(ValueError, match="already holds a reproduction"):
        reproduce(out, seeds=(0, 1), config=tiny(), jobs=1, progress=False)
    # Resuming with another config must not silently reuse the finished runs.
    with pytest.raises(ValueError, match=r"holds another run \(its config.episodes: 3 in the run, 4 now\)"):
        reproduce(out, seeds=(0, 1), config=tiny(episodes=4), jobs=1, progress=False, resume=True)
