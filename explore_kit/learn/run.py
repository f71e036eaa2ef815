"""One training run from start to finish (Sec. IV-A), for `train` and a population alike.

    run = Run.start(config, "map1", "curiosity", seed=0, out_dir="runs/c0")  # or resume=True
    try:
        while not run.done:
            row = <play episode run.episode: act with run.epsilon_at(k) at its k-th step,
                   learn with run.learner, stop after at most run.steps_left steps>
            run.end_episode(row)   # target sync, selection, validation, log, checkpoint
        run.finish()               # last.pt, best.pt, no checkpoint left
    finally:
        run.close()

`train` plays each episode with `episode.run_episode`; a population steps many runs in lock
step and ends their episodes through the same `end_episode`, so a run folder is written the
same way by both.

With a step budget (TrainConfig.total_steps) a run is done once it has taken that many env
steps (`env_steps`, the steps of its ended episodes, kept in its checkpoint); its last
episode is cut at the budget (`budget_reached`: truncated, not a collision).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace

import numpy as np
import torch

from explore_kit.config import TrainConfig
from explore_kit.learn.agent import DDQNAgent, epsilon_at, epsilon_at_step
from explore_kit.learn.replay import ReplayBuffer
from explore_kit.learn.curiosity import make_curiosity
from explore_kit.learn.episode import make_env
from explore_kit.learn.learner import Learner
from explore_kit.learn.options import check_options, uses_coverage, uses_curiosity
from explore_kit.learn.rewards import IntrinsicNormalizer
from explore_kit.learn.selection import Selection
from explore_kit.learn.validation import Validator
from explore_kit.store.run_folder import BEST_FILE, BEST_PAPER_FILE, LAST_FILE, MAP_DIGEST, RunFolder
from explore_kit.world.maps import load_map
from explore_kit.world.stacking import StudyEnv
from explore_kit.world.starts import map_fingerprint


def map_digest(map_name) -> str:
    """The map's content as a hash: its grid, resolution, origin (`starts.map_fingerprint`) and
    start pose, so a map edited between a kill and --resume is refused by name."""
    occ_map = load_map(map_name)
    digest = hashlib.sha256(map_fingerprint(occ_map).encode())
    digest.update(repr(None if occ_map.start is None else tuple(map(float, occ_map.start))).encode())
    return digest.hexdigest()[:16]


def run_context(config: TrainConfig, map_name, reward: str, seed: int) -> dict:
    """What a run is, as its folder's config.json stores it (`RunFolder.open`): the map's name
    and the digest of its content (`map_digest`), reward, seed, config."""
    return {"map": str(map_name), MAP_DIGEST: map_digest(map_name), "reward": reward,
            "seed": seed, "config": config.to_dict()}


def open_run_folder(out_dir, overwrite: bool, resume: bool, map_name, reward: str,
                    seed: int) -> RunFolder | None:
    """The RunFolder of `out_dir` (None: nothing written), with the call that resumes it."""
    if out_dir is None or isinstance(out_dir, RunFolder):
        return out_dir
    command = (f"train(config, map={str(map_name)!r}, reward={reward!r}, seed={seed}, "
               f"out_dir={str(out_dir)!r}, resume=True)")
    return RunFolder(out_dir, overwrite=overwrite, resume=resume, resume_command=command)


class Run:
    """Everything one training run changes: env, agent, curiosity, replay memory, RNGs, the
    selection of its best weights, and, once `start`ed with a folder, its logs, validation,
    policies and checkpoints.

    `Run(config, map_name, reward, seed)` builds the parts alone (no folder; `episode` 0);
    `Run.start` is the whole lifecycle's beginning.
    """

    def __init__(self, config: TrainConfig, map_name, reward: str, seed: int):
        check_options(config, reward)
        torch.manual_seed(seed)
        self.config, self.seed = config, seed
        n_beams, cur = config.env.n_beams, config.curiosity
        plain = config.memory == 1 and not uses_coverage(reward)
        if plain:  # the paper's env
            self.env = make_env(map_name, config)
        else:  # stacked scans and the m² each step gains (explore_kit.world.stacking)
            self.env = StudyEnv(map_name, replace(config.env, random_start=config.random_start),
                                memory=config.memory)
        obs_dim = config.memory * n_beams
        self.agent = DDQNAgent(config.agent, obs_dim=obs_dim, n_actions=3, seed=seed)
        self.curiosity = (make_curiosity(cur, obs_dim=n_beams, seed=seed + 10_000,
                                         backend=config.agent.backend)
                          if uses_curiosity(reward) else None)
        self.normalizer = None
        if self.curiosity is not None and cur.normalize != "none":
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
        self.folder: RunFolder | None = None
        self.validator: Validator | None = None
        self.episode = 0  # the next episode to play
        self.env_steps = 0  # env steps of the episodes ended so far [env steps]

    # --- the lifecycle ----------------------------------------------------------------------

    @classmethod
    def start(cls, config: TrainConfig, map_name, reward: str, seed: int, out_dir=None, *,
              overwrite: bool = False, resume: bool = False) -> Run:
        """A run ready for its next episode: built, its folder opened and checked against it,
        its checkpoint loaded (resume=True) and its logs opened from there.

        out_dir: the run folder, a path or a `RunFolder` (None: nothing written, nothing
        validated); overwrite=True empties it first. ValueError in one sentence if the folder
        holds another run, or a run while neither overwrite nor resume is set.
        """
        folder = open_run_folder(out_dir, overwrite, resume, map_name, reward, seed)
        if folder is not None:  # the folder's refusals first, read-only
            folder.check_can_open(run_context(config, map_name, reward, seed))
        # Every input is checked (options, the map, the validation starts) by building the
        # run's parts before the folder is opened: a refused run changes nothing on disk.
        run = cls(config, map_name, reward, seed)
        try:
            if folder is not None and config.selection == "validation":
                run.validator = Validator(map_name, config)
            if folder is not None:
                checkpoint = folder.open(run_context(config, map_name, reward, seed))
                run.folder = folder
                if checkpoint is not None:
                    run.episode = run.restore(checkpoint)
                    folder.restore_replay(checkpoint, run.buffer)
                folder.open_logs(run.episode, validation=config.selection == "validation",
                                 validation_every=config.validation_every)
        except BaseException:
            run.close()  # the folder as it was before (`RunFolder.abandon`), unlocked
            raise
        return run

    @property
    def done(self) -> bool:
        """True once the run has played all config.episodes episodes or, with a step budget,
        taken config.total_steps env steps."""
        budget = self.config.total_steps
        return self.episode >= self.config.episodes or (
            budget is not None and self.env_steps >= budget)

    @property
    def steps_left(self) -> int | None:
        """Env steps left in the budget before the next episode [env steps] (None: no budget)."""
        budget = self.config.total_steps
        return None if budget is None else max(0, budget - self.env_steps)

    def budget_reached(self, step: int) -> bool:
        """True if the next episode's `step`-th step (from 1) spends the last of the step
        budget: the episode ends there, truncated (always False without a budget)."""
        left = self.steps_left
        return left is not None and step >= left

    def epsilon_at(self, step: int = 0) -> float:
        """The exploration rate of the next episode's action at its step `step` (from 0):
        with AgentConfig.epsilon_decay_steps, `agent.epsilon_at_step` of the run's env step
        env_steps + step; else the episode's (`agent.epsilon_at`), the same at every step."""
        agent = self.config.agent
        if agent.epsilon_decay_steps is None:
            return epsilon_at(self.episode, agent)
        return epsilon_at_step(self.env_steps + step, agent)

    @property
    def epsilon(self) -> float:
        """The exploration rate of the next episode's first action (`epsilon_at(0)`), as its
        log row's epsilon column records it."""
        return self.epsilon_at(0)

    @property
    def reset_seed(self) -> int | None:
        """The seed of the next episode's env reset: the run's seed in episode 0, else None
        (the env's RNG goes on)."""
        return self.seed if self.episode == 0 else None

    def end_episode(self, row: dict) -> None:
        """What follows every training episode: sync the target net every target_sync_episodes
        (Table I); with a run folder, keep the weights the selection rules pick, validate when
        due (its time added to the row's wall_s), log the row and write the checkpoint. Then
        the next episode."""
        config, folder, episode = self.config, self.folder, self.episode
        if (episode + 1) % config.agent.target_sync_episodes == 0:
            self.agent.sync_target()
        self.env_steps += int(row["steps"])
        if folder is not None:
            self._keep(row, episode)
        self.episode = episode + 1

    def _keep(self, row: dict, episode: int) -> None:
        """With a run folder, after `episode`: the selected weights, the validation when due,
        the log row and the checkpoint."""
        config, folder = self.config, self.folder
        paper_file = BEST_FILE if config.selection == "paper" else BEST_PAPER_FILE
        if self.selection.is_longest(row):
            folder.save_policy(paper_file, self.agent)
        if self.validator is not None and self.validator.due(episode):
            check = self.validator.score(self.agent, episode)
            row["wall_s"] += check["wall_s"]
            folder.log_validation(check)
            if self.selection.explored_most(check):
                folder.save_policy(BEST_FILE, self.agent)
        folder.log_episode(row)
        folder.save_checkpoint(self.state(episode + 1), self.buffer, added=row["steps"])

    def finish(self) -> None:
        """The run is complete: last.pt, best.pt if no check picked one, no checkpoint left
        (nothing without a folder)."""
        if self.folder is None:
            return
        self.folder.save_policy(LAST_FILE, self.agent)
        if not self.folder.file(BEST_FILE).exists():
            self.folder.save_policy(BEST_FILE, self.agent)  # fewer episodes than one validation period
        self.folder.finish()

    def print_resume_hint(self, episode: int) -> None:
        """After a Ctrl-C in `episode`: what is kept and the call that resumes (with a folder)."""
        if self.folder is not None:
            self.folder.print_resume_hint(episode)

    def close(self) -> None:
        """Close the validator's env, the run's env and the folder (its logs and lock)."""
        for part in (self.validator, self.env, self.folder):
            if part is not None:
                part.close()

    # --- the checkpoint ---------------------------------------------------------------------

    def state(self, next_episode: int) -> dict:
        """The checkpoint after `next_episode` episodes, all but the replay memory."""
        return {"episode": next_episode,
                "env_steps": self.env_steps,
                "agent": self.agent.state_dict(),
                "curiosity": self.curiosity.state_dict() if self.curiosity is not None else {},
                "rng": json.dumps(self.rng.bit_generator.state),
                "env_rng": json.dumps(self.env.np_random.bit_generator.state),
                "torch_rng": torch.get_rng_state(),
                "selection": self.selection.state(),
                **({"normalizer": self.normalizer.state_dict()} if self.normalizer else {})}

    def restore(self, state: dict) -> int:
        """Load a `state()` back; returns the next episode. A checkpoint written before
        checkpoints counted env steps reads as 0 of them: such a run has no step budget (its
        config.json would differ) and decays epsilon over episodes."""
        self.env_steps = int(state.get("env_steps", 0))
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
