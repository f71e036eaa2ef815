"""The training protocol of Sec. IV: `train(...)` runs Double DQN on Map-1 with the extrinsic
reward alone or with curiosity and writes one CSV row per episode: config.episodes episodes
or, with a step budget (TrainConfig.total_steps), until the run has taken that many env
steps (the episode that reaches it cut there).

It keeps three policies: `best.pt`, the greedy policy that explored the most on Map-1's
validation starts (checked every 25 episodes, `validation.csv`); `best_paper.pt`, the weights
of the training episode with the most steps (the paper's rule); and `last.pt`.

The pieces live in modules of their own: `run.Run` (a run's parts and lifecycle),
`episode.run_episode`, `learner.Learner`, `selection.Selection`, `options` (rewards and
checks), `validation` (`Validator`, `evaluate`, `random_policy_baseline`). This module also
names them, so a notebook reaches all of training through `train.`.
"""

from __future__ import annotations

import itertools

from explore_kit.config import TrainConfig, paper
from explore_kit.learn.agent import DDQNAgent, epsilon_at, epsilon_at_step
from explore_kit.learn.episode import episode_row, make_env, run_episode
from explore_kit.learn.learner import Learner
from explore_kit.learn.nets import QNetwork
from explore_kit.learn.options import (ALL_REWARDS, REWARDS, SELECTIONS, STUDY_REWARDS,
                                       beyond_paper, check_options, check_reward, check_selection,
                                       uses_coverage, uses_curiosity)
from explore_kit.learn.progress import progress_bar, step_bar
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
    "SELECTIONS", "epsilon_at_step", "beyond_paper", "check_options", "check_reward",
    "check_selection", "uses_coverage", "uses_curiosity", "CsvLog", "format_row", "read_log",
    "BEST_FILE", "BEST_PAPER_FILE", "CHECKPOINT_FILE", "LAST_FILE", "LOG_COLUMNS", "LOG_FILE",
    "VALIDATION_COLUMNS", "VALIDATION_FILE", "RunFolder"]


def train(config: TrainConfig | None = None, map="map1", reward: str = "extrinsic", seed: int = 0,
          out_dir=None, recorder=None, record_every: int = 0, progress=True,
          overwrite: bool = False, resume: bool = False) -> list[dict]:
    """Train Double DQN on `map` (Map-1) for config.episodes episodes (Sec. IV-A); returns the
    log rows of the episodes this call ran.

    With a step budget (config.total_steps [env steps]) the run stops once it has taken that
    many env steps, summed over its episodes: the episode that reaches the budget is cut
    there, truncated (not a collision), so log.csv's steps sum to exactly total_steps, and
    config.episodes only bounds the episodes. With AgentConfig.epsilon_decay_steps epsilon
    falls with the run's env steps, set anew before every action (log.csv's epsilon: that
    of the episode's first action); otherwise it is fixed per episode (`epsilon_at`).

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
    the bar's line number when several runs share a terminal; over episodes, or over the
    step budget [env steps] when there is one.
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


def _actor(run: Run):
    """`act(obs)` for the run's next episode: epsilon-greedy with the run's RNG, epsilon that of
    each step (`Run.epsilon_at`: the episode's, or with AgentConfig.epsilon_decay_steps the
    run's env step's)."""
    step = itertools.count()  # the episode's steps, from 0
    return lambda obs: run.agent.act(obs, run.epsilon_at(next(step)), run.rng)


def _train_episodes(run: Run, recorder, record_every, progress, name) -> list[dict]:
    """The loop of Sec. IV-A from the run's next episode: act epsilon-greedily, learn every
    step (`run.learner`), end each episode as `Run.end_episode` does, finish the run. With a
    step budget, each episode is cut at the steps the budget leaves (`Run.steps_left`) and
    the loop ends once it is spent (`Run.done`)."""
    history = []
    episode = run.episode
    episodes = range(run.episode, run.config.episodes)
    budget = run.config.total_steps
    bar = progress_bar(episodes, progress, name) if budget is None else episodes
    steps_bar = None if budget is None else step_bar(budget, run.env_steps, progress, name)
    shown = steps_bar if steps_bar is not None else bar
    try:
        for episode in bar:
            if run.done:  # the step budget is spent
                break
            epsilon = run.epsilon
            record = recorder if (recorder is not None and record_every and episode % record_every == 0) else None
            row = run_episode(run.env, _actor(run), learner=run.learner, recorder=record,
                              episode=episode, seed=run.reset_seed, max_steps=run.steps_left)
            row["epsilon"] = epsilon
            run.end_episode(row)
            if recorder is not None:
                recorder.log_episode(row)
            history.append(row)
            if steps_bar is not None:
                steps_bar.update(row["steps"])
            if hasattr(shown, "set_postfix"):
                shown.set_postfix(episode=episode, steps=row["steps"],
                                  explored_m2=f"{row['coverage_m2']:.1f}", eps=f"{epsilon:.2f}")
    except KeyboardInterrupt:
        run.print_resume_hint(episode)
        raise
    finally:
        if steps_bar is not None:
            steps_bar.close()
    run.finish()
    return history
