import json
from dataclasses import replace

import pytest

from explore_kit.config import EnvConfig, quick
from explore_kit.reproduce import reproduce, summary_table


def tiny(episodes=3):
    return replace(quick(), episodes=episodes, eval_episodes=2, env=EnvConfig(max_steps=25))


def test_reproduce_writes_summary_figures_manifest_and_refuses_to_overwrite(tmp_path):
    out = tmp_path / "rep"
    summary = reproduce(out, seeds=(0, 1), config=tiny(), jobs=1, progress=False)
    for reward in ("curiosity", "extrinsic"):
        stats = summary[reward]["test_max_steps"]
        assert len(stats["per_seed"]) == 2 and stats["mean"] >= summary[reward]["test_min_steps"]["mean"]
        assert summary[reward]["paper"]["test_max_steps"] in (356, 283)
    for name in ["summary.json", "summary.md", "manifest.json"] + [f"fig{i}.png" for i in range(1, 8)]:
        assert (out / name).is_file(), name
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seeds"] == [0, 1] and manifest["versions"]["torch"]
    assert "| test: max episode steps (Map-2) |" in summary_table(summary)
    with pytest.raises(ValueError, match="already holds a reproduction"):
        reproduce(out, seeds=(0, 1), config=tiny(), jobs=1, progress=False)
    # Resuming with another config must not silently reuse the finished runs.
    with pytest.raises(ValueError, match="another reward, seed or config"):
        reproduce(out, seeds=(0, 1), config=tiny(episodes=4), jobs=1, progress=False, resume=True)
