"""Runs of a greedy policy without learning: the validation checks of a training run, the
test on a map's fixed start set (`evaluate`), and the random baseline every learned policy
is compared with.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from explore_kit.config import TrainConfig, paper
from explore_kit.learn.agent import DDQNAgent
from explore_kit.learn.nets import QNetwork
from explore_kit.learn.episode import episode_row, make_env, run_episode
from explore_kit.learn.policies import QPolicy, load_q_policy, q_policy
from explore_kit.learn.progress import progress_bar as _progress
from explore_kit.learn.runtime import set_torch_for_small_nets
from explore_kit.store.logs import CsvLog
from explore_kit.world.env import ExploreEnv
from explore_kit.world.episodes import EpisodeResult, Policy, run_test_episode
from explore_kit.world.starts import load_start_set

EVAL_COLUMNS = ("episode", "steps", "return_extrinsic", "collided", "coverage", "coverage_m2", "wall_s")


class Validator:
    """Every `validation_every` episodes: the greedy policy from the training map's validation
    starts (maps/NAME.validation.csv), in an env of its own so training is untouched."""

    def __init__(self, map_name, config: TrainConfig):
        self.every, self.n_beams = config.validation_every, config.env.n_beams
        self.starts = load_start_set(map_name, "validation", config.env)[: config.validation_starts]
        self.env = ExploreEnv(map_name, config.env, sim=config.env.sim)

    def due(self, episode: int) -> bool:
        """True after every `every`-th episode (episode counts from 0)."""
        return (episode + 1) % self.every == 0

    def score(self, agent: DDQNAgent, episode: int) -> dict:
        """Mean explored area [m²], mean steps and collisions of the greedy policy."""
        start = time.perf_counter()
        policy = QPolicy(agent.online) if agent.obs_dim == self.n_beams else q_policy(
            agent.online, self.n_beams)  # a Q-network of stacked scans (TrainConfig.memory)
        rows = [run_test_episode(self.env, policy, pose).row for pose in self.starts]
        return {"episode": episode,
                "explored_m2_mean": float(np.mean([r["explored_m2"] for r in rows])),
                "steps_mean": float(np.mean([r["steps"] for r in rows])),
                "collisions": int(sum(r["collided"] for r in rows)),
                "wall_s": time.perf_counter() - start}

    def close(self) -> None:
        self.env.close()


def evaluate(policy, map="map2", episodes: int | None = None, seed: int = 0, recorder=None,
             config: TrainConfig | None = None, root: str = "", out_dir=None,
             progress: bool = False) -> list[dict]:
    """Run a policy greedily (no exploration, no learning) from the map's fixed start set.

    The paper's test, played by the kit's one episode runner (`world.episodes.run_test_episode`,
    which `evaluate.protocol.run_on_starts` plays too) and logged in the training log's terms
    (coverage_m2, coverage: see EVAL_COLUMNS).

    policy: a QNetwork, the path of a saved policy (best.pt / last.pt) or a
    `world.episodes.Policy`. Episode i starts from pose i of maps/NAME.starts.csv (the same
    poses for every policy; `world.starts.load_start_set`); `episodes` defaults to
    config.eval_episodes. seed: the policy's own randomness, seed + i in episode i (only a
    random policy has any). Returns the log rows and, with `out_dir`, writes out_dir/test.csv.
    """
    config = config if config is not None else paper()
    episodes = config.eval_episodes if episodes is None else episodes
    starts = load_start_set(map, "test", config.env)
    if not 1 <= episodes <= len(starts):
        raise ValueError(f"episodes must be between 1 and {len(starts)} (the poses in the start "
                         f"set of {map}), got {episodes}.")
    set_torch_for_small_nets()
    if not isinstance(policy, Policy):
        policy = (q_policy(policy, config.env.n_beams) if isinstance(policy, QNetwork)
                  else load_q_policy(policy, n_beams=config.env.n_beams))
    env = ExploreEnv(map, config.env, sim=config.env.sim)  # the world config.env.sim names
    if recorder is not None:
        recorder.log_map(env.map, root=root)

    log = None
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        log = CsvLog(Path(out_dir) / "test.csv", columns=EVAL_COLUMNS)
    rows = []
    try:
        for episode in _progress(range(episodes), progress, f"test {root or 'policy'}"):
            start = time.perf_counter()
            result = run_test_episode(env, policy, starts[episode], seed=seed + episode,
                                      recorder=recorder, episode=episode, root=root)
            row = paper_test_row(episode, result, start)
            if recorder is not None:
                recorder.log_episode(row, root=root)
            if log is not None:
                log.write(row)
            rows.append(row)
    finally:
        if log is not None:
            log.close()
        env.close()
    return rows


def paper_test_row(episode: int, result: EpisodeResult, start: float) -> dict:
    """One test episode as a row of the training log (`episode.episode_row`: no intrinsic
    reward, no loss); start: the episode's perf_counter() [s]."""
    r = result.row
    ended = {"step": r["steps"], "collided": r["collided"], "coverage": r["explored_frac"],
             "coverage_m2": r["explored_m2"]}
    return episode_row(episode, ended, result.return_extrinsic, None, [], [], start)


def random_policy_baseline(map="map1", episodes: int = 100, seed: int = 0,
                           config: TrainConfig | None = None) -> list[dict]:
    """Uniformly random actions: the baseline every learned policy is compared with."""
    config = config if config is not None else paper()
    env = make_env(map, config)
    rng = np.random.default_rng(seed)
    rows = [run_episode(env, lambda obs: int(rng.integers(3)), episode=e,
                        seed=seed if e == 0 else None) for e in range(episodes)]
    env.close()
    return rows
