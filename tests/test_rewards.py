"""Beyond the paper in training (issue 9): normalised and relabelled intrinsic rewards, the
coverage reward, observation memory, and one sentence for each bad option."""

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from explore_kit.learn.agent import DDQNAgent
from explore_kit.learn.checkpoints import load_policy
from explore_kit.learn.replay import ReplayBuffer
from explore_kit.config import AgentConfig, CuriosityConfig, paper, quick
from explore_kit.learn.policies import StackedQPolicy, load_q_policy
from explore_kit.world.stacking import StudyEnv
from explore_kit.learn.rewards import IntrinsicNormalizer, RunningMeanStd
from explore_kit.learn.train import Learner, Run, beyond_paper, check_options, evaluate, train
from test_run_folder import CtrlCAt  # the stand-in recorder that stops a run


def tiny(episodes=4, **changes):
    base = quick()
    return replace(base, episodes=episodes, eval_episodes=2, validation_every=2, validation_starts=2,
                   env=replace(base.env, max_steps=40), **changes)


def test_running_mean_std_matches_numpy():
    values = np.random.default_rng(0).gamma(2.0, 0.01, 500)
    stats = RunningMeanStd()
    for v in values:
        stats.update(float(v))
    assert stats.mean == pytest.approx(values.mean(), rel=1e-3)
    assert stats.var == pytest.approx(values.var(), rel=1e-2)  # the prior's 1e-4 weight


@pytest.mark.parametrize("kind", ["std", "centred"])
def test_the_normaliser_divides_by_the_std_of_the_discounted_intrinsic_return(kind):
    rewards = np.random.default_rng(1).gamma(2.0, 0.005, 300)
    norm = IntrinsicNormalizer(kind, gamma=0.99)
    out = [norm(float(r)) for r in rewards]
    returns, ret = [], 0.0
    for r in rewards:
        ret = 0.99 * ret + r
        returns.append(ret)
    std = np.std(returns)
    centre = rewards.mean() if kind == "centred" else 0.0
    assert out[-1] == pytest.approx((rewards[-1] - centre) / std, rel=1e-2)
    if kind == "centred":  # below-average novelty is paid less than nothing
        assert min(out) < 0 < max(out)
    else:
        assert min(out) > 0
    batch = norm.normalize(torch.tensor(rewards[:3], dtype=torch.float32))  # no update
    assert norm.normalize(float(rewards[0])) == pytest.approx(float(batch[0]), rel=1e-5)


class SpyAgent:
    """Records the batch its update got."""

    def __init__(self):
        self.batches = []

    def update(self, batch):
        self.batches.append(batch)
        return 0.0


class ConstantCuriosity:
    def __init__(self, value):
        self.value = value

    def intrinsic_reward(self, obs, action, next_obs):
        return self.value

    def intrinsic_rewards(self, obs, action, next_obs):
        return torch.full((len(obs),), 2 * self.value)

    def update(self, batch):
        return 0.0


def transitions(learner, n=4):
    rng = np.random.default_rng(0)
    for _ in range(n):
        learner(rng.random(200, dtype=np.float32), 1, -1.0, rng.random(200, dtype=np.float32), False)


def test_relabel_stores_the_rest_and_adds_the_current_intrinsic_reward_to_each_batch():
    buffer = ReplayBuffer(10, 200, np.random.default_rng(0))
    agent = SpyAgent()
    learner = Learner(agent, buffer, ConstantCuriosity(0.25), 10.0, 2, relabel=True)
    transitions(learner)
    assert np.all(buffer.reward[:4] == -1.0)  # r_ext alone in the memory
    assert all(torch.allclose(b.reward, torch.full((2,), -1.0 + 10.0 * 0.5)) for b in agent.batches)


def test_normalised_stored_reward_and_the_paper_form_by_default():
    buffer = ReplayBuffer(10, 200, np.random.default_rng(0))
    norm = IntrinsicNormalizer("std", 0.99)
    reference = IntrinsicNormalizer("std", 0.99)
    learner = Learner(SpyAgent(), buffer, ConstantCuriosity(0.25), 10.0, 64, normalizer=norm)
    transitions(learner, 3)
    expected = [np.float32(-1.0 + 10.0 * reference(0.25)) for _ in range(3)]
    assert list(buffer.reward[:3]) == expected
    plain = ReplayBuffer(10, 200, np.random.default_rng(0))
    transitions(Learner(SpyAgent(), plain, ConstantCuriosity(0.25), 10.0, 64), 3)
    assert np.all(plain.reward[:3] == np.float32(-1.0 + 10.0 * 0.25))


def test_the_study_env_stacks_scans_oldest_first_and_measures_the_gain():
    env = StudyEnv("map1", paper().env, memory=3)
    obs, info = env.reset(seed=0)
    first_area = info["coverage_m2"]
    assert obs.shape == (600,) and np.array_equal(obs[:200], obs[400:])
    history, gains = [obs[-200:]] * 3, []
    for action in (0, 1, 0, 0):
        obs, *_, info = env.step(action)
        history = history[1:] + [env.ranges.copy()]
        gains.append(env.gain_m2)
        assert np.array_equal(obs, np.concatenate(history))
    assert sum(gains) == pytest.approx(info["coverage_m2"] - first_area)
    assert min(gains) >= 0 and max(gains) > 0
    env.close()


def test_the_coverage_reward_is_extrinsic_plus_scale_times_the_gained_area():
    config = replace(tiny(1), curiosity=CuriosityConfig(coverage_scale=2.0))
    run = Run(config, "map1", "coverage", 0)
    obs, _ = run.env.reset(seed=0)
    next_obs, reward, terminated, *_ = run.env.step(0)
    run.learner(obs, 0, reward, next_obs, terminated)
    assert run.buffer.reward[0] == np.float32(reward + 2.0 * run.env.gain_m2)
    assert run.env.gain_m2 > 0 and run.curiosity is None
    run.close()


def test_a_memory_run_trains_saves_a_stacked_policy_and_is_evaluated_with_stacked_scans(tmp_path):
    config = replace(tiny(3), memory=2)
    train(config, reward="curiosity", seed=0, out_dir=tmp_path / "run", progress=False)
    net = load_policy(tmp_path / "run" / "best.pt", n_inputs=None)
    assert net.n_inputs == 400
    policy = load_q_policy(tmp_path / "run" / "best.pt", n_beams=200)
    assert isinstance(policy, StackedQPolicy) and policy.memory == 2
    rows = evaluate(tmp_path / "run" / "best.pt", map="map2", episodes=1, config=config)
    assert rows[0]["steps"] >= 1
    # By hand: the stack of the episode's scans gives the same actions.
    policy.reset(0)
    scans = [np.random.default_rng(i).random(200, dtype=np.float32) for i in range(3)]
    stacks = [np.concatenate([scans[0], scans[0]]), np.concatenate(scans[:2]), np.concatenate(scans[1:])]
    for scan, stack in zip(scans, stacks):
        assert policy.act(scan, None) == int(net(torch.from_numpy(stack)).argmax())


def test_a_policy_of_a_part_scan_is_refused_with_load_policys_sentence(tmp_path):
    agent = DDQNAgent(AgentConfig(), obs_dim=150)
    agent.save(tmp_path / "odd.pt")
    with pytest.raises(ValueError, match="maps 150 inputs to 3 actions; expected 200 inputs"):
        load_q_policy(tmp_path / "odd.pt", n_beams=200)


@pytest.mark.parametrize("changes, reward, message", [
    ({}, "novelty", "Unknown reward 'novelty': use 'extrinsic', 'curiosity', 'coverage' or 'curiosity+coverage'."),
    ({"curiosity": CuriosityConfig(module="vae")}, "curiosity",
     "Unknown curiosity module 'vae': use 'forward', 'rnd' or 'icm'."),
    ({"curiosity": CuriosityConfig(normalize="minmax")}, "curiosity",
     "Unknown intrinsic reward normalisation 'minmax': use 'none', 'std' or 'centred'."),
    ({"memory": 0}, "extrinsic", "memory (scans the Q-network sees) must be a whole number of at least 1, got 0."),
    ({"curiosity": CuriosityConfig(scale=0.0)}, "curiosity",
     "CuriosityConfig.scale must be a positive number, got 0.0."),
    ({"curiosity": CuriosityConfig(coverage_scale=-1.0)}, "coverage",
     "CuriosityConfig.coverage_scale must be a positive number, got -1.0."),
])
def test_bad_options_are_one_sentence_before_anything_runs(tmp_path, changes, reward, message):
    config = replace(tiny(1), **changes)
    with pytest.raises(ValueError) as error:
        check_options(config, reward)
    assert str(error.value) == message
    with pytest.raises(ValueError, match=message.split(":")[0].split(" must")[0].replace("(", r"\(").replace(")", r"\)")):
        train(config, reward=reward, out_dir=tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def test_the_defaults_are_the_papers_form():
    assert beyond_paper(paper(), "curiosity") == [] and beyond_paper(paper(), "extrinsic") == []
    cur = CuriosityConfig()
    assert (cur.module, cur.normalize, cur.relabel, paper().memory) == ("forward", "none", False, 1)
    assert beyond_paper(replace(paper(), memory=2), "coverage") == ["reward 'coverage'", "memory 2"]


@pytest.mark.parametrize("reward, curiosity, memory", [
    ("curiosity", CuriosityConfig(module="rnd", normalize="centred", relabel=True), 1),
    ("curiosity+coverage", CuriosityConfig(module="icm", normalize="std"), 2),
])
def test_a_cut_run_with_the_new_options_resumes_exactly(tmp_path, reward, curiosity, memory):
    config = replace(tiny(4), curiosity=curiosity, memory=memory)
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    train(config, reward=reward, seed=3, out_dir=whole, progress=False)
    with pytest.raises(KeyboardInterrupt):
        train(config, reward=reward, seed=3, out_dir=cut, progress=False, recorder=CtrlCAt(2),
              record_every=1)
    train(config, reward=reward, seed=3, out_dir=cut, progress=False, resume=True)
    strip = lambda p: [line.rsplit(",", 1)[0] for line in p.read_text().splitlines()]
    assert strip(cut / "log.csv") == strip(whole / "log.csv")
    assert (cut / "last.pt").read_bytes() == (whole / "last.pt").read_bytes()
    assert not math.isnan(float(strip(whole / "log.csv")[-1].split(",")[3]))  # return_intrinsic
