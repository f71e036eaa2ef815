"""The training and test protocol of Sec. IV: small functions a notebook can call one by one.

`train(...)` runs Double DQN on Map-1 with the extrinsic reward alone or with curiosity and
writes one CSV row per episode. It keeps three policies: `best.pt`, the greedy policy that
explored the most on Map-1's validation starts (checked every 25 episodes, `validation.csv`);
`best_paper.pt`, the weights of the training episode with the most steps (the paper's rule);
and `last.pt`. `evaluate(...)` runs a saved policy greedily on Map-2's fixed start set.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from .agent import DDQNAgent, QNetwork, ReplayBuffer, load_policy
from .config import AgentConfig, TrainConfig, paper
from .curiosity import Curiosity
from .env import ExploreEnv

REWARDS = ("extrinsic", "curiosity")
LOG_COLUMNS = (
    "episode", "steps", "return_extrinsic", "return_intrinsic", "mean_intrinsic", "coverage",
    "coverage_m2", "epsilon", "loss_q", "loss_forward", "wall_s",
)
EVAL_COLUMNS = ("episode", "steps", "return_extrinsic", "collided", "coverage", "coverage_m2", "wall_s")
VALIDATION_COLUMNS = ("episode", "explored_m2_mean", "steps_mean", "collisions", "wall_s")
LOG_FILE, BEST_FILE, LAST_FILE, CHECKPOINT_FILE = "log.csv", "best.pt", "last.pt", "checkpoint.pt"
BEST_PAPER_FILE, VALIDATION_FILE = "best_paper.pt", "validation.csv"
SELECTIONS = ("validation", "paper")


# --- pieces -----------------------------------------------------------------------------------


def epsilon_at(episode: int, config: AgentConfig) -> float:
    """Exploration rate of an episode: linear from epsilon_start to epsilon_end over
    epsilon_decay_episodes, then constant (the paper gives no schedule)."""
    if config.epsilon_decay_episodes <= 0:
        return config.epsilon_end
    progress = min(1.0, episode / config.epsilon_decay_episodes)
    return config.epsilon_start + progress * (config.epsilon_end - config.epsilon_start)


def check_reward(reward: str) -> str:
    """The reward setting, or a ValueError naming the allowed ones."""
    if reward not in REWARDS:
        raise ValueError(f"Unknown reward {reward!r}: use 'extrinsic' or 'curiosity'.")
    return reward


def make_env(map_name, config: TrainConfig) -> ExploreEnv:
    """The env of a run: the map, the run's EnvConfig, and random starts if the run asks."""
    return ExploreEnv(map_name, replace(config.env, random_start=config.random_start))


def format_row(row: dict, columns=LOG_COLUMNS) -> str:
    """One CSV line; floats with 10 significant digits, so equal runs give equal bytes."""
    def fmt(value):
        if isinstance(value, bool):
            return str(int(value))
        if isinstance(value, float):
            return "nan" if math.isnan(value) else format(value, ".10g")
        return str(value)
    return ",".join(fmt(row[c]) for c in columns)


class CsvLog:
    """A CSV file with a header, one row written and flushed at a time."""

    def __init__(self, path: Path, columns=LOG_COLUMNS, append: bool = False):
        self.columns = columns
        self.file = open(path, "a" if append else "w", encoding="utf-8")
        if not append:
            self.file.write(",".join(columns) + "\n")
            self.file.flush()

    def write(self, row: dict) -> None:
        self.file.write(format_row(row, self.columns) + "\n")
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def read_log(path) -> list[dict]:
    """The rows of a per-episode CSV as dicts of floats (int for `episode` and `steps`)."""
    lines = Path(path).read_text().splitlines()
    header = lines[0].split(",")
    rows = []
    for line in lines[1:]:
        row = {k: float(v) for k, v in zip(header, line.split(","))}
        for k in ("episode", "steps", "start"):
            if k in row:
                row[k] = int(row[k])
        rows.append(row)
    return rows


def run_episode(env, act, *, learner=None, recorder=None, episode=0, root="", seed=None,
                options=None) -> dict:
    """Play one episode with `act(obs) -> action`; returns its log row.

    `seed` and `options` go to `env.reset` (options={"pose": (x, y, heading)} sets the start).
    `learner(obs, action, reward, next_obs, terminated) -> (r_int, loss_q, loss_f)` is
    called after every step while training (None when testing). With a recorder, every step
    is logged: pose, scan, explored cells and the 200 ranges.
    """
    start = time.perf_counter()
    obs, info = env.reset(seed=seed, options=options)
    ret_ext = ret_int = 0.0
    curious = False  # whether an intrinsic reward was computed this episode
    losses_q, losses_f = [], []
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
            if loss_q is not None:
                losses_q.append(loss_q)
            if loss_f is not None:
                losses_f.append(loss_f)
        ret_ext += reward
        if not math.isnan(r_int):
            curious = True
            ret_int += r_int
        if recorder is not None:
            explored = None
            if env.coverage.n_seen != seen_logged:
                explored, seen_logged = env.coverage.explored, env.coverage.n_seen
            recorder.log_step(episode=episode, step=info["step"], pose=env.pose,
                              ranges=env.ranges, scan_xy=None,
                              explored=explored, reward_extrinsic=reward,
                              reward_intrinsic=0.0 if math.isnan(r_int) else r_int, root=root)
        obs = next_obs
        if terminated or truncated:
            break
    steps = info["step"]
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


class Learner:
    """One env transition in, one gradient step of each network out (Sec. IV-A).

    Stores (S_t, A_t, R_t, S_t+1, done) in the replay memory with R_t = R_ext + scale * R_int
    (curiosity) or R_ext (extrinsic), then, once the memory holds a batch, takes one Double DQN
    step and, with curiosity, one forward-model step on the same batch.
    """

    def __init__(self, agent: DDQNAgent, buffer: ReplayBuffer, curiosity: Curiosity | None,
                 scale: float, batch_size: int):
        self.agent, self.buffer, self.curiosity = agent, buffer, curiosity
        self.scale, self.batch_size = scale, batch_size

    def __call__(self, obs, action, reward, next_obs, terminated):
        r_int = math.nan
        total = reward
        if self.curiosity is not None:
            r_int = self.curiosity.intrinsic_reward(obs, action, next_obs)
            total = reward + self.scale * r_int
        self.buffer.add(obs, action, total, next_obs, terminated)
        if len(self.buffer) < self.batch_size:
            return r_int, None, None
        batch = self.buffer.sample(self.batch_size)
        loss_q = self.agent.update(batch)
        loss_f = self.curiosity.update(batch) if self.curiosity is not None else None
        return r_int, loss_q, loss_f


# --- train ------------------------------------------------------------------------------------


def set_torch_for_small_nets() -> None:
    """One thread and denormals flushed to zero: fastest for 64-unit nets, and part of what
    makes a seed give the same log byte for byte (both change the floating-point results)."""
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)


def prepare_out_dir(out_dir, overwrite: bool = False, resume: bool = False) -> Path:
    """Create the run folder; refuse one that already holds a run unless told what to do."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"Output path '{out}' is a file, not a folder.")
    has_run = (out / LOG_FILE).exists()
    if resume:
        if not (out / CHECKPOINT_FILE).exists():
            raise FileNotFoundError(
                f"Cannot resume: '{out / CHECKPOINT_FILE}' does not exist (the run finished, "
                f"or never started).")
    elif has_run and not overwrite:
        raise ValueError(
            f"Output folder '{out}' already holds a run: pass --overwrite to replace it or "
            f"--resume to continue it."
        )
    out.mkdir(parents=True, exist_ok=True)
    return out


def _save_checkpoint(path: Path, *, episode, agent, curiosity, buffer, rng, best, config, reward, seed):
    """Everything needed to continue a run exactly: networks, optimisers, memory, RNG state."""
    torch.save({
        "episode": episode,
        "agent": agent.state_dict(),
        "curiosity": curiosity.state_dict() if curiosity is not None else {},
        "buffer": buffer.state_dict(),
        "rng": json.dumps(rng.bit_generator.state),
        "best": json.dumps(best),
        "config": json.dumps(config.to_dict()),
        "reward": reward,
        "seed": seed,
    }, path)


def _load_checkpoint(path: Path) -> dict:
    try:
        return torch.load(path, weights_only=True)
    except Exception:
        raise ValueError(f"Checkpoint '{path}' is corrupt or not an explore_kit checkpoint.") from None


def check_selection(config: TrainConfig) -> None:
    """ValueError in one sentence if the selection rule or its validation numbers are off."""
    if config.selection not in SELECTIONS:
        raise ValueError(f"Unknown selection {config.selection!r}: use 'validation' or 'paper'.")
    if config.selection == "validation" and (config.validation_every <= 0 or config.validation_starts <= 0):
        raise ValueError(f"validation_every and validation_starts must be at least 1, got "
                         f"{config.validation_every} and {config.validation_starts}.")


class Validator:
    """Every `validation_every` episodes: the greedy policy from the training map's validation
    starts (maps/NAME.validation.csv), in an env of its own so training is untouched."""

    def __init__(self, map_name, config: TrainConfig):
        from .evaluation import load_start_set

        self.every = config.validation_every
        self.starts = load_start_set(map_name, "validation", config.env)[: config.validation_starts]
        self.env = ExploreEnv(map_name, config.env)

    def due(self, episode: int) -> bool:
        """True after every `every`-th episode (episode counts from 0)."""
        return (episode + 1) % self.every == 0

    def score(self, agent: DDQNAgent, episode: int) -> dict:
        """Mean explored area [m²], mean steps and collisions of the greedy policy."""
        from .baselines import QPolicy
        from .evaluation import run_test_episode

        start = time.perf_counter()
        policy = QPolicy(agent.online)
        rows = [run_test_episode(self.env, policy, pose).row for pose in self.starts]
        return {"episode": episode,
                "explored_m2_mean": float(np.mean([r["explored_m2"] for r in rows])),
                "steps_mean": float(np.mean([r["steps"] for r in rows])),
                "collisions": int(sum(r["collided"] for r in rows)),
                "wall_s": time.perf_counter() - start}

    def close(self) -> None:
        self.env.close()


def train(config: TrainConfig | None = None, map="map1", reward: str = "extrinsic", seed: int = 0,
          out_dir=None, recorder=None, record_every: int = 0, progress: bool = True,
          overwrite: bool = False, resume: bool = False, position: int = 0,
          resume_command: str | None = None) -> list[dict]:
    """Train Double DQN on `map` (Map-1) for config.episodes episodes; returns the log rows.

    reward: "extrinsic" (Eq. 8 alone) or "curiosity" (Eq. 8 + scale * Eq. 9).
    out_dir: folder for log.csv, validation.csv, best.pt, best_paper.pt, last.pt, config.json
    (None: nothing written, nothing validated). With config.selection "validation", best.pt
    holds the greedy policy that explored the most on the validation starts and best_paper.pt
    the weights of the longest training episode; with "paper", best.pt is the latter. The
    time spent validating is added to the `wall_s` of the episode it followed.
    recorder: an explore_kit.recording.Recorder; curves are logged every episode, per-step
    data every `record_every` episodes (0: never).
    Ctrl-C stops cleanly: the log is kept, checkpoint.pt is saved, and resume=True goes on.
    Sets torch to one thread with denormals flushed (`set_torch_for_small_nets`).
    """
    config = config if config is not None else paper()
    check_reward(reward)
    check_selection(config)
    set_torch_for_small_nets()
    if config.episodes <= 0:
        raise ValueError(f"episodes must be at least 1, got {config.episodes}.")
    torch.manual_seed(seed)
    env = make_env(map, config)
    agent = DDQNAgent(config.agent, obs_dim=config.env.n_beams, n_actions=3, seed=seed)
    curiosity = (Curiosity(config.curiosity, obs_dim=config.env.n_beams, seed=seed + 10_000)
                 if reward == "curiosity" else None)
    rng = np.random.default_rng(seed)
    buffer = ReplayBuffer(config.agent.buffer_size, config.env.n_beams, rng)
    learner = Learner(agent, buffer, curiosity, config.curiosity.scale, config.agent.batch_size)
    best = {"steps": -1, "coverage": -1.0, "episode": -1, "validation_m2": -1.0,
            "validation_episode": -1}
    first_episode = 0
    out = validator = validation_log = None
    paper_file = BEST_FILE if config.selection == "paper" else BEST_PAPER_FILE
    if out_dir is not None:
        out = prepare_out_dir(out_dir, overwrite=overwrite, resume=resume)
        if resume:
            first_episode, best = _restore(out, config, reward, seed, agent, curiosity, buffer, rng)
        (out / "config.json").write_text(json.dumps(
            {"reward": reward, "map": str(map), "seed": seed, "config": config.to_dict()}, indent=2))
        if config.selection == "validation":
            validator = Validator(map, config)
            validation_log = CsvLog(out / VALIDATION_FILE, columns=VALIDATION_COLUMNS, append=resume)
    log = CsvLog(out / LOG_FILE, append=resume) if out is not None else None
    if recorder is not None:
        recorder.log_map(env.map)
    history = []
    bar = _progress(range(first_episode, config.episodes), progress, f"{reward} seed {seed}", position)
    episode = first_episode
    try:
        for episode in bar:
            epsilon = epsilon_at(episode, config.agent)
            act = lambda obs: agent.act(obs, epsilon, rng)
            record = recorder if (recorder is not None and record_every and episode % record_every == 0) else None
            row = run_episode(env, act, learner=learner, recorder=record, episode=episode,
                              seed=seed if episode == 0 else None)
            row["epsilon"] = epsilon
            if (episode + 1) % config.agent.target_sync_episodes == 0:
                agent.sync_target()
            if out is not None:
                if (row["steps"], row["coverage"]) > (best["steps"], best["coverage"]):
                    best.update(steps=row["steps"], coverage=row["coverage"], episode=episode)
                    agent.save(out / paper_file)
                if validator is not None and validator.due(episode):
                    check = validator.score(agent, episode)
                    validation_log.write(check)
                    row["wall_s"] += check["wall_s"]
                    if check["explored_m2_mean"] > best["validation_m2"]:
                        best.update(validation_m2=check["explored_m2_mean"], validation_episode=episode)
                        agent.save(out / BEST_FILE)
                log.write(row)
            if recorder is not None:
                recorder.log_episode(row)
            history.append(row)
            if hasattr(bar, "set_postfix"):
                bar.set_postfix(steps=row["steps"], explored_m2=f"{row['coverage_m2']:.1f}",
                                eps=f"{epsilon:.2f}")
        episode = config.episodes
    except KeyboardInterrupt:
        if out is not None:
            _save_checkpoint(out / CHECKPOINT_FILE, episode=episode, agent=agent, curiosity=curiosity,
                             buffer=buffer, rng=rng, best=best, config=config, reward=reward, seed=seed)
            command = resume_command or f"explore-kit train --reward {reward} --seed {seed} --out {out} --resume"
            print(f"\nStopped at episode {episode}; the log is kept in {out / LOG_FILE}. "
                  f"Resume with: {command}")
        raise
    finally:
        for open_file in (log, validation_log, validator):
            if open_file is not None:
                open_file.close()
        env.close()
    if out is not None:
        agent.save(out / LAST_FILE)
        if validator is not None and not (out / BEST_FILE).exists():
            agent.save(out / BEST_FILE)  # fewer episodes than one validation period
        (out / CHECKPOINT_FILE).unlink(missing_ok=True)  # the run is complete: nothing to resume
    return history


def _restore(out: Path, config, reward, seed, agent, curiosity, buffer, rng):
    """Load checkpoint.pt into the fresh objects; returns (next episode, best so far)."""
    state = _load_checkpoint(out / CHECKPOINT_FILE)
    saved = (state.get("reward"), state.get("seed"), state.get("config"))
    if saved != (reward, seed, json.dumps(config.to_dict())):
        raise ValueError(
            f"Checkpoint '{out / CHECKPOINT_FILE}' belongs to another run "
            f"(reward {saved[0]!r}, seed {saved[1]!r}, or another config)."
        )
    agent.load_state_dict(state["agent"])
    if curiosity is not None:
        curiosity.load_state_dict(state["curiosity"])
    buffer.load_state_dict(state["buffer"])
    rng.bit_generator.state = json.loads(state["rng"])
    # Drop log rows past the checkpoint (an episode cut by Ctrl-C is replayed).
    log_path = out / LOG_FILE
    lines = log_path.read_text().splitlines(keepends=True)
    log_path.write_text("".join(lines[: 1 + state["episode"]]))
    validation_path = out / VALIDATION_FILE
    if validation_path.exists():
        lines = validation_path.read_text().splitlines(keepends=True)
        kept = [line for line in lines[1:] if int(line.split(",")[0]) < state["episode"]]
        validation_path.write_text("".join(lines[:1] + kept))
    best = {"validation_m2": -1.0, "validation_episode": -1, **json.loads(state["best"])}
    return state["episode"], best


def _progress(iterable, enabled: bool, desc: str, position: int = 0):
    if not enabled:
        return iterable
    from tqdm.auto import tqdm

    return tqdm(iterable, desc=desc, unit="ep", position=position, leave=True, dynamic_ncols=True)


# --- evaluate ---------------------------------------------------------------------------------


def evaluate(policy, map="map2", episodes: int | None = None, seed: int = 0, recorder=None,
             config: TrainConfig | None = None, root: str = "", out_dir=None,
             progress: bool = False) -> list[dict]:
    """Run a policy greedily (no exploration, no learning) from the map's fixed start set.

    policy: a QNetwork, the path of a saved policy (best.pt / last.pt) or a
    `baselines.Policy`. Episode i starts from pose i of maps/NAME.starts.csv (the same poses
    for every policy; `evaluation.load_start_set`); `episodes` defaults to
    config.eval_episodes. seed: the policy's own randomness, seed + i in episode i (only a
    random policy has any). Returns the log rows and, with `out_dir`, writes out_dir/test.csv.
    """
    from .baselines import Policy, QPolicy
    from .evaluation import load_start_set

    config = config if config is not None else paper()
    episodes = config.eval_episodes if episodes is None else episodes
    starts = load_start_set(map, "test", config.env)
    if not 1 <= episodes <= len(starts):
        raise ValueError(f"episodes must be between 1 and {len(starts)} (the poses in the start "
                         f"set of {map}), got {episodes}.")
    set_torch_for_small_nets()
    if not isinstance(policy, Policy):
        policy = QPolicy(policy if isinstance(policy, QNetwork)
                         else load_policy(policy, n_inputs=config.env.n_beams))
    env = ExploreEnv(map, config.env)
    if recorder is not None:
        recorder.log_map(env.map, root=root)
    act = lambda obs: policy.act(obs, env.pose)

    log = None
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        log = CsvLog(Path(out_dir) / "test.csv", columns=EVAL_COLUMNS)
    rows = []
    try:
        for episode in _progress(range(episodes), progress, f"test {root or 'policy'}"):
            policy.reset(seed + episode)
            row = run_episode(env, act, recorder=recorder, episode=episode, root=root,
                              options={"pose": tuple(starts[episode])})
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
