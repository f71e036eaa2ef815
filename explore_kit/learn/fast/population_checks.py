"""Which training runs can share a population (`population.train_population`): what each run
is (`PopulationRun`) and the check that refuses, before anything is trained, runs that cannot
share the stacked networks (`check_population`).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

from explore_kit.config import TrainConfig
from explore_kit.learn.options import ALL_REWARDS, check_reward, check_selection, uses_curiosity


class PopulationRun(NamedTuple):
    """One member of a population: its reward, seed, run folder (None: nothing written) and
    config (None: the population's)."""

    reward: str
    seed: int
    out_dir: object = None
    config: TrainConfig | None = None


STACKED_MODULE = "forward"
"""The curiosity module whose nets a population stacks (the paper's forward model); RND and
ICM members compute their reward and update alone."""


def stacks_curiosity(config: TrainConfig, reward: str) -> bool:
    """Whether a run's curiosity module joins the population's stacked forward models."""
    return uses_curiosity(reward) and config.curiosity.module == STACKED_MODULE


def _shared(config: TrainConfig, reward: str) -> dict:
    """The settings every member of a population must share: the stacked nets' shapes and
    what the batched update computes with one number for all."""
    shared = {"n_beams (observation size)": config.env.n_beams,
              "agent.hidden_sizes": config.agent.hidden_sizes,
              "agent.batch_size": config.agent.batch_size,
              "agent.loss": config.agent.loss,
              "agent.target": config.agent.target,
              "agent.gamma": config.agent.gamma}
    if stacks_curiosity(config, reward):
        shared.update({"curiosity.hidden_sizes": config.curiosity.hidden_sizes,
                       "curiosity.error": config.curiosity.error})
    return shared


POPULATION_PATH = {"curiosity.relabel": False, "memory": 1}
"""The options a population does not implement: each must have this value (train() runs the
others). Any reward, curiosity module and normalisation is fine."""


def _option(config: TrainConfig, name: str):
    """A config field by its dotted name ("agent.target"); None if this config has none."""
    value = config
    for part in name.split("."):
        value = getattr(value, part, None)
    return value


def check_population(specs: list[PopulationRun]) -> None:
    """ValueError in one sentence, before anything is trained, if the runs cannot share a
    population: no runs, a backend other than "fast", an option it does not implement
    (`POPULATION_PATH`), two runs in one folder, or runs that differ in a setting of `_shared`."""
    if not specs:
        raise ValueError("A population needs at least one run.")
    for spec in specs:
        check_reward(spec.reward, ALL_REWARDS)
        check_selection(spec.config)
        if spec.config.episodes <= 0:
            raise ValueError(f"episodes must be at least 1, got {spec.config.episodes}.")
        if spec.config.agent.backend != "fast":
            raise ValueError(f"Population training stacks the fast backend's flat weights: run "
                             f"{spec.reward} seed {spec.seed} has backend "
                             f"{spec.config.agent.backend!r}, use 'fast'.")
        for name, supported in POPULATION_PATH.items():
            value = _option(spec.config, name)
            if value is not None and value != supported:
                raise ValueError(f"Population training does not implement {name} {value!r} "
                                 f"(only {supported!r}): train run {spec.reward} seed "
                                 f"{spec.seed} alone with train().")
    folders = [Path(getattr(s.out_dir, "path", s.out_dir)).resolve()  # a path or a RunFolder
               for s in specs if s.out_dir is not None]
    if len(set(folders)) != len(folders):
        raise ValueError("Two runs of the population share a run folder: give each its own out_dir.")
    reference = _shared(specs[0].config, "extrinsic")
    curious = [s for s in specs if stacks_curiosity(s.config, s.reward)]
    reference_curious = _shared(curious[0].config, "curiosity") if curious else {}
    for spec in specs:
        for key, value in _shared(spec.config, spec.reward).items():
            expected = reference[key] if key in reference else reference_curious[key]
            if value != expected:
                raise ValueError(f"The runs of a population must agree on {key}: run "
                                 f"{spec.reward} seed {spec.seed} has {value!r}, another run "
                                 f"{expected!r}.")
