"""Focused guards for the population mutants of `make mutants` (scripts/mutants.py), and the
check that every mutant's line is still in the library.

The population steps K runs at once and claims each run gets exactly what it gets trained
alone. tests/test_population.py checks that claim on whole run folders, byte for byte, and
catches these mutants too, but says only that a file differs. These tests check the rules
themselves where a slip would hide: what a member stores in its replay memory (the done flag
of a truncated step, the intrinsic reward's scale, epsilon), and one batched update of
Q-networks and forward models against each run's own update, before and after a target sync.
"""

import copy
import importlib.util
import itertools
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from explore_kit.config import EnvConfig, quick
from explore_kit.learn import train as train_module
from explore_kit.learn.agent import DDQNAgent
from explore_kit.learn.replay import ReplayBuffer
from explore_kit.learn.curiosity import make_curiosity
from explore_kit.learn.fast.population import Member, Population, train_population
from explore_kit.learn.fast.population_checks import PopulationRun
from explore_kit.learn.runtime import set_torch_for_small_nets
from explore_kit.learn.train import epsilon_at, train
from explore_kit.world.env import ExploreEnv

ROOT = Path(__file__).resolve().parent.parent


def load_mutants():
    spec = importlib.util.spec_from_file_location("mutants", ROOT / "scripts" / "mutants.py")
    mutants = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mutants)
    return mutants


def test_every_mutant_names_a_line_that_occurs_once_in_the_package():
    """Wherever a refactor moves them, the mutants' lines must each be in explore_kit once."""
    mutants = load_mutants()
    assert len(mutants.CATALOGUE) >= 10
    assert len({m.name for m in mutants.CATALOGUE}) == len(mutants.CATALOGUE)
    problems = [mutants.problem(m, mutants.occurrences(ROOT, m.line)) for m in mutants.CATALOGUE]
    assert [p for p in problems if p] == []
    for mutant in mutants.CATALOGUE:
        assert mutant.replacement.strip() != mutant.line.strip(), mutant.name
        for test in mutant.tests:
            assert (ROOT / test.split("::")[0]).is_file(), (mutant.name, test)


# --- what a member stores ---------------------------------------------------------------------


def short(episodes=6):
    """Short episodes: some end in a collision, some are cut at 30 steps; epsilon falls every
    episode (quick(): over 20)."""
    return replace(quick(), episodes=episodes, env=EnvConfig(max_steps=30))


def watched(monkeypatch, training):
    """Run `training()` with spies; per Run built: the (reward, done) it stored, the
    (terminated, truncated, reward) of its env's steps and the epsilon of its every action."""
    runs, stored, steps, epsilons = [], defaultdict(list), defaultdict(list), defaultdict(list)

    def spy(cls, name, record):
        original = getattr(cls, name)

        def wrapper(self, *args, **kwargs):
            result = original(self, *args, **kwargs)
            record(self, result, *args)
            return result
        monkeypatch.setattr(cls, name, wrapper)

    with monkeypatch.context():
        spy(train_module.Run, "__init__", lambda run, _, *a: runs.append(run))
        spy(ReplayBuffer, "add", lambda buffer, _, obs, action, reward, next_obs, terminated:
            stored[id(buffer)].append((reward, terminated)))
        spy(ExploreEnv, "step", lambda env, result, action:
            steps[id(env)].append((result[2], result[3], result[1])))
        spy(DDQNAgent, "act", lambda agent, _, obs, epsilon, rng:
            epsilons[id(agent)].append(epsilon))
        rows = training()
    return rows, [{"stored": stored[id(run.buffer)], "steps": steps[id(run.env)],
                   "epsilons": epsilons[id(run.agent)]} for run in runs]


def test_a_population_member_stores_what_train_stores(monkeypatch):
    config = short()
    runs = [("curiosity", 4, None), ("extrinsic", 5, None)]
    rows, together = watched(monkeypatch, lambda: train_population(config, runs=runs))
    scale = config.curiosity.scale
    for (reward, seed, _), got, run_rows in zip(runs, together, rows):
        _, (alone,) = watched(monkeypatch, lambda: train(config, reward=reward, seed=seed,
                                                         progress=False))
        assert got["stored"] == alone["stored"], reward  # reward and done of every transition
        assert got["epsilons"] == alone["epsilons"], reward

        # And what that is: done only where the episode really terminated (a collision); a
        # step cut at max_steps still has a future.
        assert len(got["stored"]) == len(got["steps"]) == sum(r["steps"] for r in run_rows)
        assert any(t for t, _, _ in got["steps"]) and any(c for _, c, _ in got["steps"])
        assert [done for _, done in got["stored"]] == [t for t, _, _ in got["steps"]]
        # R_ext + scale * R_int: the intrinsic part sums to scale times the logged return.
        extra = [r - ext for (r, _), (_, _, ext) in zip(got["stored"], got["steps"])]
        if reward == "extrinsic":
            assert extra == [0.0] * len(extra)
        else:
            assert min(extra) > 0
            assert sum(extra) == pytest.approx(scale * sum(r["return_intrinsic"] for r in run_rows),
                                               rel=1e-6)
        # Epsilon: epsilon_at of each episode, one value per episode in turn.
        per_episode = [value for value, _ in itertools.groupby(got["epsilons"])]
        assert per_episode == [epsilon_at(e, config.agent) for e in range(config.episodes)]


# --- one batched update -----------------------------------------------------------------------


def population_with_full_memories(rewards=("curiosity", "extrinsic", "curiosity")):
    """Members of `rewards` (seeds 0, 1, ...), target nets unlike their online nets, replay
    memories holding 100 random transitions (a quarter of them collisions: -100, done), and
    a twin of each (agent, curiosity, memory) that will learn alone."""
    set_torch_for_small_nets()
    config = quick()
    noise = torch.Generator().manual_seed(7)
    rng = np.random.default_rng(7)
    members = [Member(PopulationRun(reward, seed, None, config), "map1", False, False)
               for seed, reward in enumerate(rewards)]
    twins = []
    for member in members:
        agent, n = member.run.agent, config.env.n_beams
        agent.target.load_state_dict({key: value + 0.3 * torch.randn(value.shape, generator=noise)
                                      for key, value in agent.target.state_dict().items()})
        for _ in range(100):
            collided = rng.random() < 0.25
            member.run.buffer.add(rng.random(n, dtype=np.float32), int(rng.integers(3)),
                                  -100.0 if collided else float(rng.random()),
                                  rng.random(n, dtype=np.float32), collided)
        twin_agent = DDQNAgent(config.agent, obs_dim=n, n_actions=3, seed=member.spec.seed)
        twin_agent.load_state_dict(agent.state_dict())
        twin_curiosity = None
        if member.run.curiosity is not None:
            twin_curiosity = make_curiosity(config.curiosity, obs_dim=n, seed=0,
                                            backend=config.agent.backend)
            twin_curiosity.load_state_dict(member.run.curiosity.state_dict())
        twins.append((twin_agent, twin_curiosity, copy.deepcopy(member.run.buffer)))
    population = Population(members)
    for member in members:
        member.begin_episode()  # its episode sums, where the population's update puts the losses
    return population, twins


def close(population):
    for member in population.members:
        member.close()


def assert_update_is_each_runs_own(population, twins):
    """One batched update of the population, one update of each twin on the batch its memory
    draws: the same TD and forward-model losses, the same weights after."""
    population._learn()
    for member, (agent, curiosity, buffer) in zip(population.members, twins):
        batch = buffer.sample(member.config.agent.batch_size)
        assert member.sums.losses_q[-1] == pytest.approx(agent.update(batch), rel=1e-5)
        for net in ("online", "target"):
            for key, value in agent.state_dict()[net].items():
                torch.testing.assert_close(member.run.agent.state_dict()[net][key], value,
                                           rtol=1e-5, atol=1e-6)
        if curiosity is not None:
            assert member.sums.losses_f[-1] == pytest.approx(curiosity.update(batch), rel=1e-5)
            for key, value in curiosity.state_dict()["model"].items():
                torch.testing.assert_close(member.run.curiosity.state_dict()["model"][key], value,
                                           rtol=1e-5, atol=1e-6)


def test_the_population_update_is_the_agents_update_on_every_row():
    """Eq. 7 with the online nets picking and the target nets valuing, each run's own Huber
    loss and forward-model loss: row by row what DDQNAgent.update and Curiosity.update do."""
    population, twins = population_with_full_memories()
    try:
        assert_update_is_each_runs_own(population, twins)
        assert_update_is_each_runs_own(population, twins)
    finally:
        close(population)


def test_the_population_target_nets_follow_every_sync():
    """After each member's sync_target (w' <- w), the population values the next actions with
    the synced target nets, as the agents alone do."""
    population, twins = population_with_full_memories(("extrinsic", "curiosity"))
    try:
        assert_update_is_each_runs_own(population, twins)  # the online nets move away
        for member, (agent, _, _) in zip(population.members, twins):
            member.run.agent.sync_target()
            agent.sync_target()
        assert_update_is_each_runs_own(population, twins)
    finally:
        close(population)
