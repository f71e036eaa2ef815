"""The safety veto around any policy (`evaluate.vetoed`) and its '+veto' policies in compare."""

import numpy as np
import pytest

from explore_kit.config import EnvConfig
from explore_kit.evaluate.baselines import FORWARD, LEFT, RIGHT
from explore_kit.evaluate.compare import expand_policies, run_compare
from explore_kit.evaluate.vetoed import VetoedPolicy, roomier_side
from explore_kit.world.env import ExploreEnv
from explore_kit.world.episodes import Policy, run_test_episode
from explore_kit.world.starts import load_start_set

TWIN = EnvConfig(sim="twin", max_steps=150)


class Straight(Policy):
    """Always forward: into the first wall ahead."""

    name = "straight"

    def __init__(self):
        self.last_action = None

    def reset(self, seed: int) -> None:
        self.last_action = None

    def act(self, obs, pose) -> int:
        self.last_action = FORWARD
        return FORWARD


def test_the_veto_keeps_a_policy_that_drives_into_walls_off_them():
    env = ExploreEnv("map2", TWIN, sim="twin")
    starts = load_start_set("map2", "test", TWIN)[:5]
    raw = [run_test_episode(env, Straight(), s).row for s in starts]
    policy = VetoedPolicy(Straight(), TWIN)
    vetoed = [run_test_episode(env, policy, s).row for s in starts]
    env.close()
    assert sum(r["collided"] for r in raw) == 5  # straight ahead always ends in a wall
    assert sum(r["collided"] for r in vetoed) <= 1
    assert np.mean([r["steps"] for r in vetoed]) > np.mean([r["steps"] for r in raw])
    assert policy.vetoes > 0 and policy.policy.last_action in (LEFT, RIGHT, FORWARD)


def test_the_wrapped_policy_is_told_the_action_taken():
    env = ExploreEnv("map2", TWIN, sim="twin")
    obs, info = env.reset(options={"pose": tuple(load_start_set("map2", "test", TWIN)[0])})
    policy = VetoedPolicy(Straight(), TWIN)
    policy.reset(0)
    taken = []
    for _ in range(150):
        taken.append(policy.act(obs, info["pose"]))
        assert policy.policy.last_action == taken[-1]
        obs, _, terminated, truncated, info = env.step(taken[-1])
        if terminated or truncated:
            break
    env.close()
    assert set(taken) - {FORWARD}  # some drives were replaced by turns
    assert policy.vetoes == sum(a != FORWARD for a in taken)


def test_roomier_side_reads_beams_from_right_to_left():
    obs = np.ones(200)
    obs[:100] = 0.2  # walls close on the right
    assert roomier_side(obs) == LEFT
    assert roomier_side(obs[::-1]) == RIGHT


def test_veto_words_in_policies_expand_like_the_policy_they_wrap():
    specs = expand_policies(["reflex", "reflex+veto", "results/explorer+veto"], TWIN)
    labels = [s.label for s in specs]
    assert labels == ["reflex", "reflex+veto", "explorer+veto"]
    assert [s.vetoed for s in specs] == [False, True, True]
    assert specs[1].baseline == "reflex" and len(specs[2].files) == 5
    for word in ("+veto", "spinner+veto"):
        with pytest.raises(ValueError, match="Unknown policy .*'\\+veto' after it"):
            expand_policies([word], TWIN)


def test_compare_runs_a_vetoed_policy_and_keeps_it_apart_from_the_raw_one():
    specs = expand_policies(["wall", "wall+veto"], TWIN)
    out = run_compare(specs, ["map2"], 3, TWIN, jobs=1, progress=False)
    raw, vetoed = out[("wall", "map2")], out[("wall+veto", "map2")]
    assert raw.explored_m2.shape == vetoed.explored_m2.shape == (1, 3)
    again = run_compare(specs[1:], ["map2"], 3, TWIN, jobs=1, progress=False)[("wall+veto", "map2")]
    assert np.array_equal(again.explored_m2, vetoed.explored_m2)  # deterministic
