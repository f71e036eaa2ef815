"""Notebook 03's "train your agent": the student's pieces (Exercises 5-7 of
`explore_kit.course.ex03_double_dqn`) plugged into the paper's training loop on the twin world,
200 episodes on Map-1 (`train_your_agent`), and what the notebook measures of the result
(`greedy_episodes`, `record_greedy_episode`, `first_vs_last`)."""

from __future__ import annotations

import numpy as np
import torch

from explore_kit.learn.agent import DDQNAgent
from explore_kit.course.ex03_double_dqn import check_ex_03_5, check_ex_03_6, check_ex_03_7


LAB_EPISODES = 200
"""Episodes of the lab's training run on Map-1 (the paper: 1,000)."""


def lab_config(episodes: int = LAB_EPISODES):
    """The paper's TrainConfig (Table I) for `episodes` episodes on the twin world, with the
    epsilon decay scaled as the episodes are (300 of 1,000 -> 60 of 200), as notebook 05 does."""
    from explore_kit import config

    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be an int of at least 1, got {episodes!r}.")
    paper = config.paper()
    decay = max(1, round(paper.agent.epsilon_decay_episodes * episodes / paper.episodes))
    return config.with_changes(paper, episodes=int(episodes),
                               env=config.with_changes(paper.env, sim="twin"),
                               agent=config.with_changes(paper.agent, epsilon_decay_episodes=decay))


class PluggedAgent(DDQNAgent):
    """A `DDQNAgent` whose TD target and action choice are the student's functions (None: the
    library's own). td_target(q_online_next, q_target_next, reward, done, gamma) -> (B,) and
    epsilon_greedy(q_values, epsilon, rng) -> int, both on numpy arrays."""

    def __init__(self, config, td_target=None, epsilon_greedy=None, seed: int = 0):
        super().__init__(config, obs_dim=200, n_actions=3, seed=seed)
        self.my_target, self.my_act = td_target, epsilon_greedy

    def td_target(self, reward, next_obs, done) -> torch.Tensor:
        if self.my_target is None:
            return super().td_target(reward, next_obs, done)
        q_online, q_target = self.online.predict(next_obs).numpy(), self.target.predict(next_obs).numpy()
        y = self.my_target(q_online, q_target, reward.numpy(), done.numpy(), self.gamma)
        return torch.as_tensor(np.asarray(y, dtype=np.float32))

    def act(self, obs, epsilon: float, rng: np.random.Generator) -> int:
        if self.my_act is None:
            return super().act(obs, epsilon, rng)
        return int(self.my_act(self.q_values(obs), epsilon, rng))


def pieces_to_use(td_target=None, buffer_class=None, epsilon_greedy=None) -> dict:
    """{"td_target", "buffer_class", "epsilon_greedy": the student's piece if its check
    (Exercises 5, 6, 7) passes, else None (the library's)}, and prints which is used."""
    from explore_kit.learn.replay import ReplayBuffer

    given = {"td_target": (td_target, check_ex_03_5, "the library's double_dqn_target"),
             "buffer_class": (buffer_class, check_ex_03_6, "the library's ReplayBuffer"),
             "epsilon_greedy": (epsilon_greedy, check_ex_03_7, "the library's DDQNAgent.act")}
    use = {}
    for name, (piece, check, library) in given.items():
        passed = piece is not None and check(piece).passed
        use[name] = piece if passed else None
        print(f"{name}: " + ("yours" if passed else f"{library} (yours does not pass its check yet)"))
    if use["buffer_class"] is None:
        use["buffer_class"] = ReplayBuffer
    return use


def train_your_agent(td_target=None, buffer_class=None, epsilon_greedy=None, config=None,
                     seed: int = 0, recorder=None, record_every: int = 25):
    """Double DQN on Map-1 with your pieces: the loop of `train.train` without a run folder.

    td_target, epsilon_greedy: functions as in `PluggedAgent` (None: the library's);
    buffer_class: a replay memory class (capacity, obs_dim, rng) with add, sample and len (None:
    `ReplayBuffer`). config: a TrainConfig (default `lab_config()`: 200 episodes, twin world).
    recorder: an `explore_kit.show.recording.Recorder`; every episode's row is logged as a curve,
    and every `record_every`-th episode's steps (pose, scan, explored cells; 0: none).
    Returns (rows, agent): one log row per episode (steps, return_extrinsic, coverage_m2 [m²],
    epsilon, wall_s [s], ...) and the trained `PluggedAgent`. With all three None and the same
    config and seed the rows are `train.train`'s.
    """
    from explore_kit.learn.agent import epsilon_at
    from explore_kit.learn.episode import make_env, run_episode
    from explore_kit.learn.learner import Learner
    from explore_kit.learn.replay import ReplayBuffer
    from explore_kit.learn.runtime import set_torch_for_small_nets

    config = config if config is not None else lab_config()
    set_torch_for_small_nets()
    torch.manual_seed(seed)
    env = make_env("map1", config)
    agent = PluggedAgent(config.agent, td_target, epsilon_greedy, seed=seed)
    rng = np.random.default_rng(seed)        # epsilon-greedy and batches, as a library run
    memory = (buffer_class or ReplayBuffer)(config.agent.buffer_size, 200, rng)
    learner = Learner(agent, memory, None, 0.0, config.agent.batch_size)
    if recorder is not None:
        recorder.log_map(env.map)
    rows = []
    try:
        for episode in range(config.episodes):
            epsilon = epsilon_at(episode, config.agent)
            steps_of = recorder if recorder is not None and record_every and episode % record_every == 0 else None
            row = run_episode(env, lambda obs: agent.act(obs, epsilon, rng), learner=learner,
                              recorder=steps_of, episode=episode, seed=seed if episode == 0 else None)
            row["epsilon"] = epsilon
            episodes_done = episode + 1
            if episodes_done % config.agent.target_sync_episodes == 0:
                agent.sync_target()             # w' <- w every 7 episodes (Table I), as learn.run does
            if recorder is not None:
                recorder.log_episode(row)
            rows.append(row)
    finally:
        env.close()
    return rows, agent


def greedy_episodes(agent, config=None, n_starts: int = 10) -> dict:
    """The agent's greedy policy (no exploration, no learning) from each of the first `n_starts`
    fixed validation starts of Map-1, in config's world (default `lab_config()`):
    {"explored_m2" [m²], "steps", "collided"}, arrays of one value per start in the starts'
    order, so two agents pair by start."""
    from explore_kit.learn.policies import QPolicy
    from explore_kit.world.env import ExploreEnv
    from explore_kit.world.episodes import run_test_episode
    from explore_kit.world.starts import load_start_set

    config = config if config is not None else lab_config()
    starts = load_start_set("map1", "validation", config.env)[:n_starts]
    if len(starts) < n_starts:
        raise ValueError(f"Map-1 has {len(starts)} validation starts, fewer than the {n_starts} asked for.")
    env = ExploreEnv("map1", config.env, sim=config.env.sim)
    try:
        policy = QPolicy(agent.online)
        rows = [run_test_episode(env, policy, pose).row for pose in starts]
    finally:
        env.close()
    return {key: np.array([row[key] for row in rows]) for key in ("explored_m2", "steps", "collided")}


def record_greedy_episode(agent, recorder, config=None, start: int = 0) -> dict:
    """One greedy episode of the agent (no exploration, no learning) from Map-1's validation start
    number `start`, every step logged to `recorder` (a Recorder: the map, then pose, scan and
    explored cells); returns its row (steps, collided, explored_m2 [m²], ...)."""
    from explore_kit.learn.policies import QPolicy
    from explore_kit.world.env import ExploreEnv
    from explore_kit.world.episodes import run_test_episode
    from explore_kit.world.starts import load_start_set

    config = config if config is not None else lab_config()
    starts = load_start_set("map1", "validation", config.env)
    if isinstance(start, bool) or not isinstance(start, (int, np.integer)) or not 0 <= start < len(starts):
        raise ValueError(f"start must be a validation start number in 0..{len(starts) - 1}, got {start!r}.")
    env = ExploreEnv("map1", config.env, sim=config.env.sim)
    try:
        recorder.log_map(env.map)
        row = run_test_episode(env, QPolicy(agent.online), starts[start], recorder=recorder).row
    finally:
        env.close()
    recorder.log_episode({"episode": 0, "steps": row["steps"], "coverage_m2": row["explored_m2"]})
    recorder.flush()
    return row


def first_vs_last(rows: list[dict], key: str, n: int = 20) -> dict:
    """The mean of `key` over the last n episodes minus the first n, with a 95 % bootstrap
    interval (unpaired), and what it decides: {"first", "last", "difference", "low", "high",
    "n", "verdict"}; "too few to decide" with fewer than 10 episodes a side."""
    from explore_kit.evaluate import intervals

    if not rows or key not in rows[0]:
        raise ValueError(f"The rows hold no column {key!r}.")
    n = min(int(n), len(rows) // 2)
    if n < 1:
        raise ValueError(f"Two episodes at least are needed to compare the first and the last, got {len(rows)}.")
    values = np.array([float(r[key]) for r in rows])
    first, last = values[:n], values[-n:]
    d, low, high = intervals.difference_ci(last, first)
    few = intervals.too_few(n)
    verdict = few or ("not decided" if not intervals.decided(low, high)
                      else ("higher at the end" if d > 0 else "lower at the end"))
    return {"first": float(first.mean()), "last": float(last.mean()), "difference": d, "low": low,
            "high": high, "n": n, "verdict": verdict}
