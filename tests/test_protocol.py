"""The training protocol of Sec. IV-A and the kit's choices, checked with spies on `train()`.

One short run per reward is watched from inside: every env step, every stored transition,
every epsilon-greedy action, every target sync and validation check. Each rule below fails
if training breaks it (`make mutants` applies such breaks one at a time and expects a failure).
"""

from dataclasses import replace

import pytest
import torch

import explore_kit.learn.train as train_module
from explore_kit.learn.agent import DDQNAgent
from explore_kit.learn.replay import ReplayBuffer
from explore_kit.config import EnvConfig, quick
from explore_kit.learn.curiosity import Curiosity
from explore_kit.world.env import ExploreEnv
from explore_kit.store.logs import read_log
from explore_kit.store.run_folder import RunFolder
from explore_kit.learn.train import Run, Validator, epsilon_at, train

CONFIG = replace(quick(), episodes=16, validation_every=5, validation_starts=2,
                 env=EnvConfig(max_steps=40))
"""16 episodes of at most 40 steps: some end in a collision, some are truncated; the target
net syncs after episodes 6 and 13, validation checks follow episodes 4, 9 and 14, and episode
15 comes after the last check."""


def snapshot(agent) -> dict:
    """Copies of the online and target weights."""
    state = agent.state_dict()
    return {net: {k: v.clone() for k, v in state[net].items()} for net in ("online", "target")}


def same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


class Watch:
    """What one `train()` call did, recorded by spies on the kit's classes."""

    def __init__(self, tmp_path, reward: str):
        monkeypatch = pytest.MonkeyPatch()  # the spies watch this call only
        self.episode = None
        self.steps, self.stored, self.intrinsic, self.epsilons = [], [], [], []
        self.syncs, self.checks, self.episode_ends, self.episode_starts = [], [], [], []
        self.run = None
        watch = self

        def spy(cls, name, before=None, after=None):
            original = getattr(cls, name)

            def wrapper(self, *args, **kwargs):
                if before:
                    before(self, *args, **kwargs)
                result = original(self, *args, **kwargs)
                if after:
                    after(self, result, *args, **kwargs)
                return result
            monkeypatch.setattr(cls, name, wrapper)

        original_run_episode = train_module.run_episode

        def run_episode(env, act, **kwargs):
            watch.episode = kwargs["episode"]
            if watch.run is not None and env is watch.run.env:
                watch.episode_starts.append((watch.episode, snapshot(watch.run.agent)))
            return original_run_episode(env, act, **kwargs)
        monkeypatch.setattr(train_module, "run_episode", run_episode)

        spy(Run, "__init__", after=lambda run, _, *a, **k: setattr(watch, "run", run))
        spy(ExploreEnv, "step", after=lambda env, result, action: (
            env is watch.run.env and watch.steps.append(
                {"reward": result[1], "terminated": result[2], "truncated": result[3]})))
        spy(ReplayBuffer, "add", before=lambda buf, obs, action, reward, next_obs, terminated:
            watch.stored.append({"reward": reward, "done": terminated}))
        spy(Curiosity, "intrinsic_reward", after=lambda cur, result, *a: watch.intrinsic.append(result))
        spy(DDQNAgent, "act", before=lambda agent, obs, epsilon, rng: watch.epsilons.append(
            (watch.episode, epsilon)))
        spy(DDQNAgent, "sync_target", after=lambda agent, result: watch.run is not None and (
            watch.syncs.append((watch.episode, snapshot(agent)))))
        spy(Validator, "score", after=lambda validator, check, agent, episode: watch.checks.append(
            (check, snapshot(agent))))
        spy(RunFolder, "log_episode", before=lambda folder, row: watch.episode_ends.append(
            (dict(row), snapshot(watch.run.agent))))

        self.out = tmp_path / reward
        try:
            train(CONFIG, reward=reward, seed=3, out_dir=self.out, progress=False)
        finally:
            monkeypatch.undo()
        self.log = read_log(self.out / "log.csv")


@pytest.fixture(scope="module")
def watched(tmp_path_factory):
    """One watched run per reward, shared by the tests of this module."""
    return {reward: Watch(tmp_path_factory.mktemp("protocol"), reward)
            for reward in ("extrinsic", "curiosity")}


@pytest.mark.parametrize("reward", ["extrinsic", "curiosity"])
def test_the_target_net_syncs_every_target_sync_episodes_and_only_then(watched, reward):
    watch = watched[reward]
    every = CONFIG.agent.target_sync_episodes
    assert [episode for episode, _ in watch.syncs] == [e for e in range(CONFIG.episodes) if (e + 1) % every == 0]
    for _, weights in watch.syncs:
        assert same(weights["target"], weights["online"])  # w' <- w
    # Between syncs the target net stays as the last sync (or the start) left it.
    synced_at = {episode + 1: weights["target"] for episode, weights in watch.syncs}
    target = watch.episode_starts[0][1]["target"]
    for episode, weights in watch.episode_starts:
        target = synced_at.get(episode, target)
        assert same(weights["target"], target), f"target changed before episode {episode}"


@pytest.mark.parametrize("reward", ["extrinsic", "curiosity"])
def test_best_pt_holds_the_weights_the_selection_rules_picked(watched, reward):
    watch = watched[reward]
    assert [check["episode"] for check, _ in watch.checks] == [4, 9, 14]
    best_check = max(watch.checks, key=lambda c: c[0]["explored_m2_mean"])  # first of the best
    saved = torch.load(watch.out / "best.pt", weights_only=True)
    assert same(saved["online"], best_check[1]["online"])
    # best_paper.pt: the weights after the longest training episode (first of the longest).
    longest = max(watch.episode_ends, key=lambda e: (e[0]["steps"], e[0]["coverage"]))
    saved = torch.load(watch.out / "best_paper.pt", weights_only=True)
    assert same(saved["online"], longest[1]["online"])
    last = torch.load(watch.out / "last.pt", weights_only=True)
    assert same(last["online"], watch.episode_ends[-1][1]["online"])
    assert not same(last["online"], best_check[1]["online"])  # so the checks above can tell


@pytest.mark.parametrize("reward", ["extrinsic", "curiosity"])
def test_truncated_transitions_are_stored_as_not_done_and_collisions_as_done(watched, reward):
    watch = watched[reward]
    assert len(watch.stored) == len(watch.steps) == sum(r["steps"] for r in watch.log)
    assert any(s["truncated"] for s in watch.steps) and any(s["terminated"] for s in watch.steps)
    for step, stored in zip(watch.steps, watch.stored):
        assert stored["done"] == step["terminated"]  # a truncated S_t+1 still has a future


@pytest.mark.parametrize("reward", ["extrinsic", "curiosity"])
def test_the_stored_reward_is_extrinsic_plus_scale_times_intrinsic(watched, reward):
    watch = watched[reward]
    scale = CONFIG.curiosity.scale
    if reward == "extrinsic":
        assert watch.intrinsic == []
        expected = [s["reward"] for s in watch.steps]
    else:
        assert len(watch.intrinsic) == len(watch.steps) and min(watch.intrinsic) > 0
        expected = [s["reward"] + scale * r for s, r in zip(watch.steps, watch.intrinsic)]
    assert [s["reward"] for s in watch.stored] == pytest.approx(expected, rel=1e-12, abs=0)
    assert {s["reward"] for s in watch.steps} == {0.0, CONFIG.env.collision_reward}


@pytest.mark.parametrize("reward", ["extrinsic", "curiosity"])
def test_epsilon_follows_epsilon_at_in_every_action_and_in_the_log(watched, reward):
    watch = watched[reward]
    assert len(watch.epsilons) == len(watch.steps)
    for episode, epsilon in watch.epsilons:
        assert epsilon == epsilon_at(episode, CONFIG.agent)
    assert [row["epsilon"] for row in watch.log] == pytest.approx(
        [epsilon_at(e, CONFIG.agent) for e in range(CONFIG.episodes)])


@pytest.mark.parametrize("reward", ["extrinsic", "curiosity"])
def test_every_network_changes_during_training(watched, reward):
    watch = watched[reward]
    start, end = watch.episode_starts[0][1], watch.episode_ends[-1][1]
    assert not same(start["online"], end["online"])
    assert not same(start["target"], end["target"])
    if reward == "curiosity":
        model = watch.run.curiosity.state_dict()["model"]
        fresh = Curiosity(CONFIG.curiosity, seed=3 + 10_000, backend=CONFIG.agent.backend)
        assert not same(fresh.state_dict()["model"], model)
        assert all(torch.isfinite(v).all() for v in model.values())


def test_every_mutant_of_make_mutants_still_matches_one_line_of_the_library():
    """`make mutants` changes these lines; if a refactor moves one, the script must follow."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("mutants", root / "scripts" / "mutants.py")
    mutants = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mutants)
    assert len(mutants.MUTANTS) >= 5
    for name, file, line, replacement in mutants.MUTANTS:
        assert (root / file).read_text().split("\n").count(line) == 1, name
        assert replacement != line
