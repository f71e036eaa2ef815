"""One episode of a run: the env it runs in, the loop that plays it, the sums it logs.

`run_episode` plays a whole episode with a policy (and a learner while training); a
population, which steps many runs in lock step, keeps the same sums with `EpisodeSums`, so
both write the same log row (`EpisodeSums.row`).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from explore_kit.config import TrainConfig
from explore_kit.world.env import ExploreEnv


def make_env(map_name, config: TrainConfig) -> ExploreEnv:
    """The env of a run: the map, the run's EnvConfig, and random starts if the run asks; in
    the world config.env.sim names, always (never the fallback of an env given no sim: a run
    whose config says pybullet is refused where pybullet is missing)."""
    return ExploreEnv(map_name, replace(config.env, random_start=config.random_start),
                      sim=config.env.sim)


class EpisodeSums:
    """What an episode in progress has summed so far: its returns and the loss of every update.

    episode: its number (from 0). The clock starts when it is made, before the env's reset.
    """

    def __init__(self, episode: int):
        self.episode, self.start = episode, time.perf_counter()
        self.ret_ext = self.ret_int = 0.0
        self.curious = False  # whether an intrinsic reward was computed this episode
        self.losses_q, self.losses_f = [], []

    def add_step(self, reward: float, r_int: float) -> None:
        """One step's extrinsic reward and raw intrinsic reward (NaN: none computed)."""
        self.ret_ext += reward
        if not math.isnan(r_int):
            self.curious = True
            self.ret_int += r_int

    def add_losses(self, loss_q: float | None, loss_f: float | None) -> None:
        """The TD loss and forward-model loss of one update (None: that net did not learn)."""
        if loss_q is not None:
            self.losses_q.append(loss_q)
        if loss_f is not None:
            self.losses_f.append(loss_f)

    def row(self, info: dict) -> dict:
        """The log row of the episode, ended with `info` (the env's last step)."""
        return episode_row(self.episode, info, self.ret_ext,
                           self.ret_int if self.curious else None, self.losses_q, self.losses_f,
                           self.start)


def run_episode(env, act, *, learner=None, recorder=None, episode=0, root="", seed=None,
                options=None, max_steps: int | None = None) -> dict:
    """Play one episode with `act(obs) -> action`; returns its log row.

    max_steps: end the episode after at most this many steps [env steps], truncated (the
    learner told terminated=False, as at the env's own limit; what a run's step budget,
    TrainConfig.total_steps, leaves); None: the env's limit alone (EnvConfig.max_steps).

    `seed` and `options` go to `env.reset` (options={"pose": (x, y, heading)} sets the start).
    `learner(obs, action, reward, next_obs, terminated) -> (r_int, loss_q, loss_f)` is
    called after every step while training (None when testing). With a recorder, every step
    is logged: pose, scan, explored cells and the 200 ranges.
    """
    sums = EpisodeSums(episode)
    obs, info = env.reset(seed=seed, options=options)
    if recorder is not None:
        # The recorder turns ranges into world-frame hits itself, a batch at a time.
        recorder.set_lidar(env.world.beam_angles, env.config.max_range_m)
        recorder.log_step(episode=episode, step=0, pose=env.pose, ranges=env.ranges,
                          scan_xy=None, explored=env.coverage.explored,
                          reward_extrinsic=0.0, reward_intrinsic=0.0, root=root)
        seen_logged = env.coverage.n_seen  # explored cells are sent only when they change
    while True:
        action = act(obs)
        next_obs, reward, terminated, truncated, info = env.step(action)
        r_int = math.nan
        if learner is not None:
            r_int, loss_q, loss_f = learner(obs, action, reward, next_obs, terminated)
            sums.add_losses(loss_q, loss_f)
        sums.add_step(reward, r_int)
        if recorder is not None:
            explored = None
            if env.coverage.n_seen != seen_logged:
                explored, seen_logged = env.coverage.explored, env.coverage.n_seen
            recorder.log_step(episode=episode, step=info["step"], pose=env.pose,
                              ranges=env.ranges, scan_xy=None,
                              explored=explored, reward_extrinsic=reward,
                              reward_intrinsic=0.0 if math.isnan(r_int) else r_int, root=root)
        obs = next_obs
        if terminated or truncated or (max_steps is not None and info["step"] >= max_steps):
            break
    return sums.row(info)


def episode_row(episode: int, info: dict, ret_ext: float, ret_int: float | None, losses_q: list,
                losses_f: list, start: float) -> dict:
    """The log row of an episode that ended with `info` (the env's last step).

    ret_ext, ret_int: the episode's summed rewards (ret_int None: no intrinsic reward was
    computed); losses_q, losses_f: the loss of every update; start: its perf_counter() [s].
    """
    steps = info["step"]
    curious = ret_int is not None
    return {
        "episode": episode,
        "steps": steps,
        "return_extrinsic": float(ret_ext),
        "return_intrinsic": float(ret_int) if curious else math.nan,
        "mean_intrinsic": float(ret_int / steps) if curious else math.nan,
        "collided": bool(info["collided"]),
        "coverage": float(info["coverage"]),
        "coverage_m2": float(info["coverage_m2"]),
        "loss_q": float(np.mean(losses_q)) if losses_q else math.nan,
        "loss_forward": float(np.mean(losses_f)) if losses_f else math.nan,
        "wall_s": time.perf_counter() - start,
    }
