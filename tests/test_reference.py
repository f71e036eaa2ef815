"""The committed reference run in results/ is what the kit's code makes now.

Reruns the first episodes of seed 0 with the manifest's preset and compares the CSV rows with
results/, byte for byte but the wall time. Floating-point results may differ across versions
of torch, numpy, pybullet or Python, so the test is skipped (with the reason) when they do.
"""

import json
from dataclasses import replace

import pytest

from explore_kit.config import paper
from explore_kit.reference import RESULTS_DIR, has_reference
from explore_kit.reproduce import versions_differ
from explore_kit.train import train

EPISODES = 6

pytestmark = pytest.mark.skipif(not has_reference(), reason="results/ holds no reference run yet")


def manifest() -> dict:
    return json.loads((RESULTS_DIR / "manifest.json").read_text())


def without_wall_time(lines):
    return [line.rsplit(",", 1)[0] for line in lines]


def test_reference_run_used_the_paper_preset():
    assert manifest()["config"] == json.loads(json.dumps(paper().to_dict())), (
        "results/ was made with another config than paper(): rerun 'explore-kit reproduce --out results'")


@pytest.mark.parametrize("reward", ["extrinsic", "curiosity"])
def test_first_episodes_match_the_reference_run(tmp_path, reward):
    differ = versions_differ(RESULTS_DIR)
    if differ:
        pytest.skip(f"versions differ from results/manifest.json: {differ}")
    train(replace(paper(), episodes=EPISODES), reward=reward, seed=0, out_dir=tmp_path, progress=False)
    ours = (tmp_path / "log.csv").read_text().splitlines()
    reference = (RESULTS_DIR / f"{reward}_seed0" / "log.csv").read_text().splitlines()
    assert without_wall_time(ours) == without_wall_time(reference[: EPISODES + 1])
