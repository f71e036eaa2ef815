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

from explore_kit.learn.agent import DDQNAgent, QNetwork, ReplayBuffer, load_policy  # noqa: F401 (notebooks)
from explore_kit.config import AgentConfig, TrainConfig, check_choice, paper
from explore_kit.learn.curiosity import Curiosity, make_curiosity
from explore_kit.world.env import ExploreEnv
from explore_kit.store.logs import CsvLog, format_row, read_log  # noqa: F401 (read_log, format_row: for notebooks)
from explore_kit.store.run_folder import (BEST_FILE, BEST_PAPER_FILE, CHECKPOINT_FILE, LAST_FILE,  # noqa: F401
                         LOG_COLUMNS, LOG_FILE, VALIDATION_COLUMNS, VALIDATION_FILE, RunFolder)
from explore_kit.learn.runtime import set_torch_for_small_nets

REWARDS = ("extrinsic", "curiosity")
"""The paper's two rewards: Eq. 8 alone, and Eq. 8 + scale * Eq. 9 (reproduce trains both)."""
STUDY_REWARDS = ("coverage", "curiosity+coverage")
"""Beyond the paper (issue 9): Eq. 8 + coverage_scale * the explored m² the step gained, and
the same plus scale * r_int ("curiosity+coverage"). `train` takes them; reproduce does not."""
ALL_REWARDS = REWARDS + STUDY_REWARDS
EVAL_COLUMNS = ("episode", "steps", "return_extrinsic", "collided", "coverage", "coverage_m2", "wall_s")
SELECTIONS = ("validation", "paper")


# --- pieces -----------------------------------------------------------------------------------


def epsilon_at(episode: int, config: AgentConfig) -> float:
    """Exploration rate of an episode: linear from epsilon_start to epsilon_end over
    epsilon_decay_episodes, then constant (the paper gives no schedule)."""
    if config.epsilon_decay_episodes <= 0:
        return config.epsilon_end
    progress = min(1.0, episode / config.epsilon_decay_episodes)
    return config.epsilon_start + progress * (config.epsilon_end - config.epsilon_start)


def check_reward(reward: str, allowed=REWARDS) -> str:
    """The reward setting, or a ValueError naming the allowed ones (by default the paper's
    two, which population training takes; `train` allows ALL_REWARDS)."""
    return check_choice(reward, allowed, "reward")


def uses_curiosity(reward: str) -> bool:
    """Whether the reward has an intrinsic part (a curiosity module)."""
    return reward in ("curiosity", "curiosity+coverage")


def uses_coverage(reward: str) -> bool:
    """Whether the reward pays the explored m² each step gains."""
    return reward in ("coverage", "curiosity+coverage")


def beyond_paper(config: TrainConfig, reward: str) -> list[str]:
    """The options of a run that are not the paper's form (issue 9), e.g. ["reward 'coverage'",
    "curiosity.module 'rnd'"]; empty for every run the kit trained before (the paper's
    protocol compares only runs for which it is)."""
    from explore_kit.config import CuriosityConfig

    found = [f"reward {reward!r}"] if reward not in REWARDS else []
    default = CuriosityConfig()
    for name in ("module", "normalize", "relabel"):
        value = getattr(config.curiosity, name)
        if value != getattr(default, name):
            found.append(f"curiosity.{name} {value!r}")
    if config.memory != 1:
        found.append(f"memory {config.memory!r}")
    return found


def check_options(config: TrainConfig, reward: str) -> None:
    """ValueError in one sentence for an unknown reward, curiosity module or normalisation, a
    memory length below 1, or a scale that is not positive."""
    from explore_kit.learn.curiosity import MODULES
    from explore_kit.world.stacking import check_memory
    from explore_kit.learn.rewards import NORMALIZATIONS

    check_reward(reward, ALL_REWARDS)
    check_choice(config.curiosity.module, MODULES, "curiosity module")
    check_choice(config.curiosity.normalize, NORMALIZATIONS, "intrinsic reward normalisation")
    check_memory(config.memory)
    for name in ("scale", "coverage_scale"):
        value = getattr(config.curiosity, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"CuriosityConfig.{name} must be a positive number, got {value!r}.")


def make_env(map_name, config: TrainConfig) -> ExploreEnv:
    """The env of a run: the map, the run's EnvConfig, and random starts if the run asks."""
    return ExploreEnv(map_name, replace(config.env, random_start=config.random_start))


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
    return episode_row(episode, info, ret_ext, ret_int if curious else None, losses_q, losses_f,
                       start)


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


class Learner:
    """One env transition in, one gradient step of each network out (Sec. IV-A).

    Stores (S_t, A_t, R_t, S_t+1, done) in the replay memory with R_t = R_ext + scale * R_int
    (curiosity) or R_ext (extrinsic), then, once the memory holds a batch, takes one Double DQN
    step and, with curiosity, one forward-model step on the same batch.

    Beyond the paper (all off by default; issue 9): `normalizer` (rewards.IntrinsicNormalizer)
    replaces R_int by its normalised value; `coverage_env` (a memory.StudyEnv) adds
    coverage_scale * the m² the step gained; `relabel` stores R_t without the intrinsic part
    and adds scale * R_int recomputed by the current module to every sampled batch; `n_beams`
    (observation memory) gives the curiosity module only the newest scan of a stack.
    The returned r_int (logged) is always the module's raw reward.
    """

    def __init__(self, agent: DDQNAgent, buffer: ReplayBuffer, curiosity: Curiosity | None,
                 scale: float, batch_size: int, *, normalizer=None, relabel: bool = False,
                 coverage_env=None, coverage_scale: float = 0.0, n_beams: int | None = None):
        self.agent, self.buffer, self.curiosity = agent, buffer, curiosity
        self.scale, self.batch_size = scale, batch_size
        self.normalizer, self.relabel = normalizer, relabel
        self.coverage_env, self.coverage_scale, self.n_beams = coverage_env, coverage_scale, n_beams
        self.study = normalizer is not None or relabel or coverage_env is not None

    def _scan(self, obs):
        """The newest scan of an observation (all of it without observation memory)."""
        return obs if self.n_beams is None else obs[..., -self.n_beams:]

    def _scans(self, batch):
        """The batch with only the newest scan of each stacked observation (memory > 1)."""
        if self.n_beams is None:
            return batch
        return batch._replace(obs=self._scan(batch.obs), next_obs=self._scan(batch.next_obs))

    def _stored_reward(self, reward: float, r_int: float) -> float:
        """R_t as stored with the options beyond the paper (see the class docstring)."""
        total = reward
        if self.coverage_env is not None:
            total = total + self.coverage_scale * self.coverage_env.gain_m2
        if self.curiosity is not None and self.relabel:
            if self.normalizer is not None:
                self.normalizer.observe(r_int)  # counted once, when collected
        elif self.curiosity is not None:
            normalized = r_int if self.normalizer is None else self.normalizer(r_int)
            total = total + self.scale * normalized
        return total

    def stored_reward(self, reward: float, r_int: float) -> float:
        """R_t as the replay memory stores it: R_ext + scale * R_int, R_ext alone without
        curiosity (r_int NaN), or with the options beyond the paper. Call it once per
        transition: a normaliser counts every call."""
        if self.study:
            return self._stored_reward(reward, r_int)
        return reward + self.scale * r_int if self.curiosity is not None else reward

    def __call__(self, obs, action, reward, next_obs, terminated):
        r_int = math.nan
        if self.curiosity is not None:
            r_int = self.curiosity.intrinsic_reward(self._scan(obs), action, self._scan(next_obs))
        total = self.stored_reward(reward, r_int)
        self.buffer.add(obs, action, total, next_obs, terminated)
        if len(self.buffer) < self.batch_size:
            return r_int, None, None
        batch = self.buffer.sample(self.batch_size)
        if self.relabel and self.curiosity is not None:
            from explore_kit.learn.rewards import batch_normalize

            fresh = self.curiosity.intrinsic_rewards(self._scan(batch.obs), batch.action,
                                                     self._scan(batch.next_obs))
            batch = batch._replace(reward=batch.reward + self.scale * batch_normalize(
                self.normalizer, fresh))
        loss_q = self.agent.update(batch)
        loss_f = self.curiosity.update(self._scans(batch)) if self.curiosity is not None else None
        return r_int, loss_q, loss_f


# --- train ------------------------------------------------------------------------------------


def check_selection(config: TrainConfig) -> None:
    """ValueError in one sentence if the selection rule or its validation numbers are off."""
    check_choice(config.selection, SELECTIONS, "selection")
    if config.selection == "validation" and (config.validation_every <= 0 or config.validation_starts <= 0):
        raise ValueError(f"validation_every and validation_starts must be at least 1, got "
                         f"{config.validation_every} and {config.validation_starts}.")


class Validator:
    """Every `validation_every` episodes: the greedy policy from the training map's validation
    starts (maps/NAME.validation.csv), in an env of its own so training is untouched."""

    def __init__(self, map_name, config: TrainConfig):
        from explore_kit.evaluate.protocol import load_start_set

        self.every, self.n_beams = config.validation_every, config.env.n_beams
        self.starts = load_start_set(map_name, "validation", config.env)[: config.validation_starts]
        self.env = ExploreEnv(map_name, config.env)

    def due(self, episode: int) -> bool:
        """True after every `every`-th episode (episode counts from 0)."""
        return (episode + 1) % self.every == 0

    def score(self, agent: DDQNAgent, episode: int) -> dict:
        """Mean explored area [m²], mean steps and collisions of the greedy policy."""
        from explore_kit.evaluate.baselines import QPolicy
        from explore_kit.evaluate.protocol import run_test_episode
        from explore_kit.world.stacking import q_policy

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


class Selection:
    """Which weights become best.pt and best_paper.pt.

    The paper's rule (Sec. IV-B): the training episode with the most steps (ties: more
    explored). The kit's rule: the validation check with the most explored area [m²].
    """

    def __init__(self):
        self.longest = {"steps": -1, "coverage": -1.0, "episode": -1}
        self.most_explored = {"explored_m2": -1.0, "episode": -1}

    def is_longest(self, row: dict) -> bool:
        """Record a training episode; True if it is the longest so far."""
        if (row["steps"], row["coverage"]) <= (self.longest["steps"], self.longest["coverage"]):
            return False
        self.longest = {"steps": row["steps"], "coverage": row["coverage"], "episode": row["episode"]}
        return True

    def explored_most(self, check: dict) -> bool:
        """Record a validation check; True if it explored more than every earlier one."""
        if check["explored_m2_mean"] <= self.most_explored["explored_m2"]:
            return False
        self.most_explored = {"explored_m2": check["explored_m2_mean"], "episode": check["episode"]}
        return True

    def state(self) -> str:
        return json.dumps({"longest": self.longest, "most_explored": self.most_explored})

    def load(self, state: str) -> None:
        saved = json.loads(state)
        self.longest, self.most_explored = saved["longest"], saved["most_explored"]


class Run:
    """Everything one training run changes: env, agent, curiosity, replay memory, RNGs."""

    def __init__(self, config: TrainConfig, map_name, reward: str, seed: int):
        check_options(config, reward)
        torch.manual_seed(seed)
        n_beams, cur = config.env.n_beams, config.curiosity
        plain = config.memory == 1 and not uses_coverage(reward)
        if plain:  # the paper's env
            self.env = make_env(map_name, config)
        else:  # stacked scans and the m² each step gains (explore_kit.world.stacking)
            from explore_kit.world.stacking import StudyEnv

            self.env = StudyEnv(map_name, replace(config.env, random_start=config.random_start),
                                memory=config.memory)
        obs_dim = config.memory * n_beams
        self.agent = DDQNAgent(config.agent, obs_dim=obs_dim, n_actions=3, seed=seed)
        self.curiosity = (make_curiosity(cur, obs_dim=n_beams, seed=seed + 10_000,
                                         backend=config.agent.backend)
                          if uses_curiosity(reward) else None)
        self.normalizer = None
        if self.curiosity is not None and cur.normalize != "none":
            from explore_kit.learn.rewards import IntrinsicNormalizer

            self.normalizer = IntrinsicNormalizer(cur.normalize, config.agent.gamma)
        self.rng = np.random.default_rng(seed)  # epsilon-greedy and replay sampling
        self.buffer = ReplayBuffer(config.agent.buffer_size, obs_dim, self.rng)
        self.learner = Learner(self.agent, self.buffer, self.curiosity, cur.scale,
                               config.agent.batch_size, normalizer=self.normalizer,
                               relabel=cur.relabel,
                               coverage_env=None if plain or not uses_coverage(reward) else self.env,
                               coverage_scale=cur.coverage_scale,
                               n_beams=None if config.memory == 1 else n_beams)
        self.selection = Selection()

    def state(self, next_episode: int) -> dict:
        """The checkpoint after `next_episode` episodes, all but the replay memory."""
        return {"episode": next_episode,
                "agent": self.agent.state_dict(),
                "curiosity": self.curiosity.state_dict() if self.curiosity is not None else {},
                "rng": json.dumps(self.rng.bit_generator.state),
                "env_rng": json.dumps(self.env.np_random.bit_generator.state),
                "torch_rng": torch.get_rng_state(),
                "selection": self.selection.state(),
                **({"normalizer": self.normalizer.state_dict()} if self.normalizer else {})}

    def restore(self, state: dict) -> int:
        """Load a `state()` back; returns the next episode."""
        self.agent.load_state_dict(state["agent"], "The checkpoint's agent")
        if self.curiosity is not None:
            self.curiosity.load_state_dict(state["curiosity"], "The checkpoint's curiosity")
        self.rng.bit_generator.state = json.loads(state["rng"])
        self.env.np_random.bit_generator.state = json.loads(state["env_rng"])
        torch.set_rng_state(state["torch_rng"])
        self.selection.load(state["selection"])
        if self.normalizer is not None:
            self.normalizer.load_state_dict(state.get("normalizer"), "The checkpoint's normaliser")
        return int(state["episode"])

    def close(self) -> None:
        self.env.close()


def train(config: TrainConfig | None = None, map="map1", reward: str = "extrinsic", seed: int = 0,
          out_dir=None, recorder=None, record_every: int = 0, progress=True,
          overwrite: bool = False, resume: bool = False) -> list[dict]:
    """Train Double DQN on `map` (Map-1) for config.episodes episodes (Sec. IV-A); returns the
    log rows of the episodes this call ran.

    reward: "extrinsic" (Eq. 8 alone) or "curiosity" (Eq. 8 + scale * Eq. 9), the paper's; or
    "coverage" / "curiosity+coverage" (STUDY_REWARDS). config.curiosity.module picks the
    curiosity, config.memory the scans the Q-network sees (`check_options`).
    out_dir: the run folder, a path or a `run_folder.RunFolder` (None: nothing written,
    nothing validated). It gets log.csv, validation.csv, config.json, best.pt (config.selection
    "validation": the greedy policy that explored the most on the validation starts;
    "paper": the weights of the longest training episode, else kept as best_paper.pt) and
    last.pt. The time spent validating is added to the `wall_s` of the episode it followed.
    A checkpoint is written after every episode, so a run cut at any moment goes on exactly
    with resume=True; overwrite=True empties the folder first.
    recorder: an explore_kit.show.recording.Recorder; curves are logged every episode, per-step
    data every `record_every` episodes (0: never). progress: a bar (True), none (False), or
    the bar's line number when several runs share a terminal.
    Sets torch to one thread with denormals flushed (`runtime.set_torch_for_small_nets`).
    """
    config = config if config is not None else paper()
    check_options(config, reward)
    check_selection(config)
    if config.episodes <= 0:
        raise ValueError(f"episodes must be at least 1, got {config.episodes}.")
    set_torch_for_small_nets()
    folder = _run_folder(out_dir, overwrite, resume, map, reward, seed)
    checkpoint = folder.open(_context(config, map, reward, seed)) if folder is not None else None
    run = validator = None
    try:
        run = Run(config, map, reward, seed)
        first = _restore(run, folder, checkpoint)
        validator = _open_logs(folder, config, map, first)
        if recorder is not None:
            recorder.log_map(run.env.map)
        return _train_episodes(run, config, seed, first, folder, validator, recorder,
                               record_every, progress, f"{reward} seed {seed}")
    finally:
        for part in (validator, run, folder):
            if part is not None:
                part.close()


def end_episode(run: Run, config: TrainConfig, folder, validator, row: dict, episode: int) -> None:
    """What follows every training episode: sync the target net every target_sync_episodes
    (Table I); with a run folder, keep the weights the selection rules pick, validate when due
    (its time added to the row's wall_s), log the row and write the checkpoint."""
    if (episode + 1) % config.agent.target_sync_episodes == 0:
        run.agent.sync_target()
    if folder is None:
        return
    paper_file = BEST_FILE if config.selection == "paper" else BEST_PAPER_FILE
    if run.selection.is_longest(row):
        folder.save_policy(paper_file, run.agent)
    if validator is not None and validator.due(episode):
        check = validator.score(run.agent, episode)
        row["wall_s"] += check["wall_s"]
        folder.log_validation(check)
        if run.selection.explored_most(check):
            folder.save_policy(BEST_FILE, run.agent)
    folder.log_episode(row)
    folder.save_checkpoint(run.state(episode + 1), run.buffer, added=row["steps"])


def _train_episodes(run: Run, config: TrainConfig, seed, first, folder, validator, recorder,
                    record_every, progress, name) -> list[dict]:
    """The loop of Sec. IV-A from episode `first`: act epsilon-greedily, learn every step,
    sync the target net every few episodes, keep the selected weights, checkpoint."""
    history = []
    episode = first
    bar = _progress(range(first, config.episodes), progress, name)
    try:
        for episode in bar:
            epsilon = epsilon_at(episode, config.agent)
            act = lambda obs: run.agent.act(obs, epsilon, run.rng)
            record = recorder if (recorder is not None and record_every and episode % record_every == 0) else None
            row = run_episode(run.env, act, learner=run.learner, recorder=record, episode=episode,
                              seed=seed if episode == 0 else None)
            row["epsilon"] = epsilon
            end_episode(run, config, folder, validator, row, episode)
            if recorder is not None:
                recorder.log_episode(row)
            history.append(row)
            if hasattr(bar, "set_postfix"):
                bar.set_postfix(steps=row["steps"], explored_m2=f"{row['coverage_m2']:.1f}",
                                eps=f"{epsilon:.2f}")
    except KeyboardInterrupt:
        if folder is not None:
            folder.print_resume_hint(episode)
        raise
    if folder is not None:
        _finish(run, folder)
    return history


def _context(config: TrainConfig, map, reward: str, seed: int) -> dict:
    """What a run is, as its folder's config.json stores it (`RunFolder.open`)."""
    return {"map": str(map), "reward": reward, "seed": seed, "config": config.to_dict()}


def _restore(run: Run, folder, checkpoint) -> int:
    """Load a folder's checkpoint (None: none) into the run; returns its first episode."""
    if checkpoint is None:
        return 0
    first = run.restore(checkpoint)
    folder.restore_replay(checkpoint, run.buffer)
    return first


def _open_logs(folder, config: TrainConfig, map, first: int) -> Validator | None:
    """Open the folder's logs from episode `first`; returns the Validator if the run has one."""
    if folder is None:
        return None
    folder.open_logs(first, validation=config.selection == "validation")
    return Validator(map, config) if config.selection == "validation" else None


def _finish(run: Run, folder) -> None:
    """The run is complete: last.pt, best.pt if no check picked one, no checkpoint left."""
    folder.save_policy(LAST_FILE, run.agent)
    if not folder.file(BEST_FILE).exists():
        folder.save_policy(BEST_FILE, run.agent)  # fewer episodes than one validation period
    folder.finish()


def _run_folder(out_dir, overwrite, resume, map, reward, seed) -> RunFolder | None:
    """The RunFolder of `out_dir` (None: nothing written), with the call that resumes it."""
    if out_dir is None or isinstance(out_dir, RunFolder):
        return out_dir
    command = (f"train(config, map={str(map)!r}, reward={reward!r}, seed={seed}, "
               f"out_dir={str(out_dir)!r}, resume=True)")
    return RunFolder(out_dir, overwrite=overwrite, resume=resume, resume_command=command)


def _progress(iterable, enabled, desc: str):
    """A tqdm bar over `iterable` (enabled: True, False, or the bar's line number)."""
    if enabled is False or enabled is None:
        return iterable
    from tqdm.auto import tqdm

    position = 0 if enabled is True else int(enabled)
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
    from explore_kit.evaluate.baselines import Policy
    from explore_kit.evaluate.protocol import load_start_set

    config = config if config is not None else paper()
    episodes = config.eval_episodes if episodes is None else episodes
    starts = load_start_set(map, "test", config.env)
    if not 1 <= episodes <= len(starts):
        raise ValueError(f"episodes must be between 1 and {len(starts)} (the poses in the start "
                         f"set of {map}), got {episodes}.")
    set_torch_for_small_nets()
    if not isinstance(policy, Policy):
        from explore_kit.world.stacking import load_q_policy, q_policy

        policy = (q_policy(policy, config.env.n_beams) if isinstance(policy, QNetwork)
                  else load_q_policy(policy, n_beams=config.env.n_beams))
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
