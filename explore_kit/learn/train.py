"""The training protocol of Sec. IV: `train(...)` runs Double DQN on Map-1 with the extrinsic
reward alone or with curiosity and writes one CSV row per episode.

It keeps three policies: `best.pt`, the greedy policy that explored the most on Map-1's
validation starts (checked every 25 episodes, `validation.csv`); `best_paper.pt`, the weights
of the training episode with the most steps (the paper's rule); and `last.pt`.

The pieces live in modules of their own: `run.Run` (a run's parts and lifecycle),
`episode.run_episode`, `learner.Learner`, `selection.Selection`, `options` (rewards and
checks), `validation` (`Validator`, `evaluate`, `random_policy_baseline`). This module also
names them, so a notebook reaches all of training through `train.`.
"""

from __future__ import annotations

from explore_kit.config import TrainConfig, paper
from explore_kit.learn.agent import DDQNAgent, epsilon_at
from explore_kit.learn.episode import episode_row, make_env, run_episode
from explore_kit.learn.learner import Learner
from explore_kit.learn.nets import QNetwork
from explore_kit.learn.options import (ALL_REWARDS, REWARDS, SELECTIONS, STUDY_REWARDS,
                                       beyond_paper, check_options, check_reward, check_selection,
                                       uses_coverage, uses_curiosity)
from explore_kit.learn.progress import progress_bar
from explore_kit.learn.replay import ReplayBuffer
from explore_kit.learn.run import Run
from explore_kit.learn.runtime import set_torch_for_small_nets
from explore_kit.learn.selection import Selection
from explore_kit.learn.validation import (EVAL_COLUMNS, Validator, evaluate,
                                          random_policy_baseline)
from explore_kit.store.logs import CsvLog, format_row, read_log
from explore_kit.store.run_folder import (BEST_FILE, BEST_PAPER_FILE, CHECKPOINT_FILE, LAST_FILE,
                                          LOG_COLUMNS, LOG_FILE, VALIDATION_COLUMNS,
                                          VALIDATION_FILE, RunFolder)

__all__ = [  # train() and, for notebooks (`train.run_episode`, ...), the pieces it is made of
    "train", "Run", "run_episode", "episode_row", "make_env", "Learner", "Selection",
    "Validator", "evaluate", "random_policy_baseline", "EVAL_COLUMNS", "epsilon_at",
    "DDQNAgent", "QNetwork", "ReplayBuffer", "REWARDS", "STUDY_REWARDS", "ALL_REWARDS",
    "SELECTIONS", "beyond_paper", "check_options", "check_reward", "check_selection",
    "uses_coverage", "uses_curiosity", "CsvLog", "format_row", "read_log", "BEST_FILE",
    "BEST_PAPER_FILE", "CHECKPOINT_FILE", "LAST_FILE", "LOG_COLUMNS", "LOG_FILE",
    "VALIDATION_COLUMNS", "VALIDATION_FILE", "RunFolder"]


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
    run = Run.start(config, map, reward, seed, out_dir, overwrite=overwrite, resume=resume)
    try:
        if recorder is not None:
            recorder.log_map(run.env.map)
        return _train_episodes(run, recorder, record_every, progress, f"{reward} seed {seed}")
    finally:
        run.close()


def _train_episodes(run: Run, recorder, record_every, progress, name) -> list[dict]:
    """The loop of Sec. IV-A from the run's next episode: act epsilon-greedily, learn every
    step (`run.learner`), end each episode as `Run.end_episode` does, finish the run."""
    history = []
    episode = run.episode
    bar = progress_bar(range(run.episode, run.config.episodes), progress, name)
    try:
        for episode in bar:
            epsilon = run.epsilon
            act = lambda obs: run.agent.act(obs, epsilon, run.rng)
            record = recorder if (recorder is not None and record_every and episode % record_every == 0) else None
            row = run_episode(run.env, act, learner=run.learner, recorder=record, episode=episode,
                              seed=run.reset_seed)
            row["epsilon"] = epsilon
            run.end_episode(row)
            if recorder is not None:
                recorder.log_episode(row)
            history.append(row)
            if hasattr(bar, "set_postfix"):
                bar.set_postfix(steps=row["steps"], explored_m2=f"{row['coverage_m2']:.1f}",
                                eps=f"{epsilon:.2f}")
    except KeyboardInterrupt:
        run.print_resume_hint(episode)
        raise
    run.finish()
    return history
