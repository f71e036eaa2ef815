"""How fast a population trains, and where a tick's time goes.

`measure_population_speed` times a population of K runs (`population.Population`) against a
single run and against the env alone, in turns, in either world (`sim`), and splits the
population's time into its parts: the world (env steps and resets), acting (epsilon-greedy,
one Q forward pass per run), the intrinsic reward (the forward models' prediction), storing
(replay memory, episode sums), the updates (sampling the batches, Eq. 7's target, the TD step
and the forward models' step) and the episode ends (log row, validation, target sync).

    speeds = measure_population_speed(k=10, sim="twin")
    speeds["population_steps_per_s_per_core"], speeds["split"]["updates"]
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np

from explore_kit.config import TrainConfig, paper
from explore_kit.learn.agent import epsilon_at
from explore_kit.learn.episode import make_env
from explore_kit.learn.fast.population import Member, Population
from explore_kit.learn.fast.population_checks import PopulationRun
from explore_kit.learn.run import Run
from explore_kit.learn.runtime import set_torch_for_small_nets

PARTS = ("world", "act", "intrinsic", "store", "updates", "episode_ends")
"""The parts of a population tick that `time_parts` measures, in the order a tick runs them."""


def _macs(sizes) -> int:
    """Multiply-adds of one input through an MLP of layer `sizes` (weights only)."""
    return sum(a * b for a, b in zip(sizes[:-1], sizes[1:]))


def update_flop_per_step(q_sizes, batch_size: int, target: str = "double",
                         fm_sizes=None) -> int:
    """Floating-point operations [flop] of the matrix products in one run's update of one env
    step (2 per multiply-add): the TD target's forward passes over the batch's next scans
    (online and target nets for Eq. 7, the target net alone for Eq. 6), the online net's
    forward and backward passes over the scans (weight gradients of every layer, input
    gradients of all but the first), and the same two for the forward model if there is one.
    Biases, activations and Adam are left out: a lower bound on the update's arithmetic."""
    def forward_backward(sizes):
        return _macs(sizes) + _macs(sizes) + _macs(sizes[1:])

    macs = (2 if target == "double" else 1) * _macs(q_sizes) + forward_backward(q_sizes)
    if fm_sizes is not None:
        macs += forward_backward(fm_sizes)
    return 2 * batch_size * macs


def sgemm_gflop_per_s(n: int = 256, seconds: float = 0.5) -> float:
    """This thread's float32 matrix-product rate [Gflop/s] on n x n matrices (torch.mm, the
    BLAS the updates call): what one core's arithmetic allows, beside what the updates reach."""
    import torch

    a, b = torch.randn(n, n), torch.randn(n, n)
    torch.mm(a, b)
    count, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        torch.mm(a, b)
        count += 1
    return 2 * n ** 3 * count / (time.perf_counter() - start) / 1e9


class _SingleRun:
    """One run stepped as train() steps it (learner.Learner: an update per env step), for timing."""

    def __init__(self, config: TrainConfig, map_name, reward: str, seed: int):
        self.run, self.config = Run(config, map_name, reward, seed), config
        self.obs = self.run.env.reset(seed=seed)[0]
        self.epsilon = epsilon_at(0, config.agent)

    def steps(self, seconds: float) -> tuple[int, float, float]:
        """Env steps for about `seconds`: (steps, wall [s], CPU [s])."""
        run, steps = self.run, 0
        wall0, cpu0 = time.perf_counter(), time.process_time()
        while time.perf_counter() - wall0 < seconds:
            action = run.agent.act(self.obs, self.epsilon, run.rng)
            next_obs, reward, terminated, truncated, _ = run.env.step(action)
            run.learner(self.obs, action, reward, next_obs, terminated)
            self.obs = run.env.reset()[0] if (terminated or truncated) else next_obs
            steps += 1
        return steps, time.perf_counter() - wall0, time.process_time() - cpu0


class _EnvAlone:
    """The env with uniformly random actions and no learning: the floor under every step."""

    def __init__(self, config: TrainConfig, map_name, seed: int):
        self.env, self.rng = make_env(map_name, config), np.random.default_rng(seed)
        self.env.reset(seed=seed)

    def steps(self, seconds: float) -> tuple[int, float, float]:
        """Env steps for about `seconds`: (steps, wall [s], CPU [s])."""
        steps, wall0, cpu0 = 0, time.perf_counter(), time.process_time()
        while time.perf_counter() - wall0 < seconds:
            _, _, terminated, truncated, _ = self.env.step(int(self.rng.integers(3)))
            if terminated or truncated:
                self.env.reset()
            steps += 1
        return steps, time.perf_counter() - wall0, time.process_time() - cpu0


def _population_steps(population: Population, seconds: float) -> tuple[int, float, float]:
    """Env steps of all members for about `seconds`: (steps, wall [s], CPU [s])."""
    steps, wall0, cpu0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - wall0 < seconds:
        steps += len(population.members)
        population.tick()
    return steps, time.perf_counter() - wall0, time.process_time() - cpu0


def time_parts(population: Population) -> dict[str, float]:
    """Wrap the population's and its members' methods so that each call adds its wall time
    [s] to its part of `PARTS`; returns that dict of seconds, which grows as the population
    ticks. For measuring only: the wrappers change no number."""
    spent = dict.fromkeys(PARTS, 0.0)

    def timed(fn, part):
        def wrapper(*args, **kwargs):
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[part] += time.perf_counter() - start
        return wrapper

    for member in population.members:
        member.run.env.step = timed(member.run.env.step, "world")
        member.begin_episode = timed(member.begin_episode, "world")  # the env's reset
        member.act = timed(member.act, "act")
        member.store = timed(member.store, "store")
        member.end_step = timed(member.end_step, "episode_ends")
    population._intrinsic_rewards = timed(population._intrinsic_rewards, "intrinsic")
    population._learn = timed(population._learn, "updates")
    return spent


def measure_population_speed(k: int = 6, reward: str = "curiosity", seconds: float = 5.0,
                             rounds: int = 3, map="map1", sim: str = "pybullet") -> dict:
    """Env steps per second per core [1/s] of a population of `k` runs and of a single run,
    both learning every step (the paper preset in world `sim`, one torch thread, so one core
    each).

    After a warm-up (both fill a batch and run), rounds A B C A B C ...: A a population
    round, B a single-run round, C the env alone (random actions, no learning: the ceiling
    of any training loop), each about `seconds` long. Returns the medians over rounds of
    the three speeds (wall time, and per CPU second of this process, which a busy machine
    disturbs less), the median ratio A/B of paired rounds with its spread (min, max), every
    round's speeds, and "split": the share of the population rounds' time in each part of
    `PARTS` (fractions summing to at most 1; the rest is the tick's own bookkeeping).

    Beside them: "updates_ceiling_steps_per_s_per_core", the rate were everything but the
    updates free (the population's rate over the updates' share: what the paper's protocol,
    one update per env step, allows on this core however fast the world);
    "update_flop_per_step" (`update_flop_per_step`), "update_gflop_per_s" (that arithmetic at
    the ceiling's rate) and "sgemm_gflop_per_s" (`sgemm_gflop_per_s`, measured after the
    rounds).
    """
    config = paper()
    config = replace(config, env=replace(config.env, sim=sim))
    set_torch_for_small_nets()
    population = Population([Member(PopulationRun(reward, seed, None, config), map, False, False)
                             for seed in range(k)])
    single = _SingleRun(config, map, reward, 100)
    env_alone = _EnvAlone(config, map, 200)
    population_members = list(population.members)
    try:
        warm = config.agent.batch_size + 20
        for _ in range(warm):  # fill a batch, then a few updates
            population.tick()
        while len(single.run.buffer) < warm:
            single.steps(0.05)
        spent = time_parts(population)
        a_rounds, b_rounds, c_rounds = [], [], []
        for _ in range(rounds):
            a_rounds.append(_population_steps(population, seconds))
            b_rounds.append(single.steps(seconds))
            c_rounds.append(env_alone.steps(seconds))
    finally:
        for member in population.members:
            member.close()
        single.run.close()
        env_alone.env.close()
    wall = lambda rounds_: [s / w for s, w, _ in rounds_]
    cpu = lambda rounds_: [s / c for s, _, c in rounds_]
    ratios = [a / b for a, b in zip(wall(a_rounds), wall(b_rounds))]
    population_wall = sum(w for _, w, _ in a_rounds)
    rate = statistics.median(wall(a_rounds))
    update_share = spent["updates"] / population_wall
    agent = population_members[0].run.agent
    curiosity = population_members[0].run.curiosity
    flop = update_flop_per_step(agent.online.layers.sizes, config.agent.batch_size,
                                config.agent.target,
                                getattr(getattr(curiosity, "model", None), "sizes", None))
    ceiling = rate / update_share if update_share > 0 else float("inf")
    return {"updates_ceiling_steps_per_s_per_core": ceiling, "update_flop_per_step": flop,
            "update_gflop_per_s": flop * ceiling / 1e9, "sgemm_gflop_per_s": sgemm_gflop_per_s(),
            "population_steps_per_s_per_core": statistics.median(wall(a_rounds)),
            "single_run_steps_per_s": statistics.median(wall(b_rounds)),
            "population_steps_per_cpu_s": statistics.median(cpu(a_rounds)),
            "single_run_steps_per_cpu_s": statistics.median(cpu(b_rounds)),
            "env_alone_steps_per_s": statistics.median(wall(c_rounds)),
            "env_alone_steps_per_cpu_s": statistics.median(cpu(c_rounds)),
            "ratio_median": statistics.median(ratios),
            "ratio_spread": (min(ratios), max(ratios)),
            "split": {part: spent[part] / population_wall for part in PARTS},
            "k": k, "reward": reward, "sim": sim, "seconds_per_round": seconds, "rounds": rounds,
            "population_rounds": wall(a_rounds), "single_rounds": wall(b_rounds),
            "env_alone_rounds": wall(c_rounds)}
