"""The committed reference run in results/ is what the kit's code makes now.

Reruns the first episodes of seed 0 with the manifest's preset and compares the log rows with
results/. What it guards: the env and its start poses, the epsilon-greedy draws, the rewards,
the Double DQN update and the curiosity (intrinsic reward, forward-model loss) of the paper
preset; a change to any of them changes these numbers.

Where the rows are identical: with the versions of Python, torch, numpy and pybullet that made
results/, on a CPU of the same kind (torch's CPU capability and the vendor, which choose torch's
and MKL's kernels; the manifest's "cpu"), the rows match byte for byte (but the wall time).
Anywhere else floating-point sums run in another order and differ in the last bits (measured:
on an AVX2-only AMD CPU the first episode's coverage reads 0.9194534144 against ...146), so
counts (episode, steps, return) must still match exactly, areas to 1e-6 and losses and
intrinsic rewards to 1e-3, relative: bits of difference in a loss stay far below that over six
episodes, while any change to the protocol moves these numbers by much more. A manifest that
did not record its CPU (results/ made before the CPU was recorded) is compared the second way.
"""

import json
import sys
from dataclasses import replace

import pytest

from explore_kit.config import from_dict, paper
from explore_kit.store.logs import read_log
from explore_kit.store.reference import RESULTS_DIR, has_reference, run_folder
from explore_kit.store.manifest import versions_differ
from explore_kit.store.run_folder import LOG_FILE
from explore_kit.learn.train import train

EPISODES = 6
EXACT = ("episode", "steps", "return_extrinsic", "epsilon")
TOLERANCE = {"coverage": 1e-6, "coverage_m2": 1e-6, "return_intrinsic": 1e-3,
             "mean_intrinsic": 1e-3, "loss_q": 1e-3, "loss_forward": 1e-3}

pytestmark = pytest.mark.skipif(not has_reference(), reason="results/ holds no reference run yet")


def manifest() -> dict:
    return json.loads((RESULTS_DIR / "manifest.json").read_text())


def without_wall_time(lines):
    return [line.rsplit(",", 1)[0] for line in lines]


def reference_preset():
    """paper() in the world results/ trained in (the manifest's env.sim; pybullet if unnamed)."""
    sim = manifest()["config"]["env"].get("sim", "pybullet")
    return replace(paper(), env=replace(paper().env, sim=sim))


def test_reference_run_used_the_paper_preset():
    # A field added since (AgentConfig.backend) reads as its default, which the run used.
    assert from_dict(manifest()["config"]) == reference_preset(), (
        "results/ was made with another config than paper(): rerun 'explore-kit reproduce --out results'")


@pytest.mark.parametrize("other_versions", [False, True], ids=["these-versions", "other-versions"])
@pytest.mark.parametrize("reward", ["extrinsic", "curiosity"])
def test_first_episodes_match_the_reference_run(tmp_path, monkeypatch, reward, other_versions):
    if other_versions:  # the comparison a machine with other versions makes, run here too
        monkeypatch.setattr(sys.modules[__name__], "versions_differ",
                            lambda out: {"torch": ("as in results/", "another")})
    train(replace(reference_preset(), episodes=EPISODES), reward=reward, seed=0, out_dir=tmp_path, progress=False)
    reference_log = run_folder(reward, 0) / LOG_FILE
    if not versions_differ(RESULTS_DIR):
        ours = (tmp_path / LOG_FILE).read_text().splitlines()
        reference = reference_log.read_text().splitlines()
        assert without_wall_time(ours) == without_wall_time(reference[: EPISODES + 1])
        return
    ours, reference = read_log(tmp_path / LOG_FILE), read_log(reference_log)[:EPISODES]
    differ = versions_differ(RESULTS_DIR)
    for mine, theirs in zip(ours, reference, strict=True):
        for column in EXACT:
            assert mine[column] == theirs[column], (column, mine["episode"], differ)
        for column, rel in TOLERANCE.items():
            assert mine[column] == pytest.approx(theirs[column], rel=rel, nan_ok=True), (
                column, mine["episode"], differ)
