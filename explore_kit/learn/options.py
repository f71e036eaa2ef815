"""What a training run may be asked to do, and the checks that refuse the rest in one sentence.

The paper's two rewards (`REWARDS`) and the study's two beyond it (`STUDY_REWARDS`), which
parts a reward needs (curiosity, coverage), the options that are not the paper's form
(`beyond_paper`), and the checks `train` and a population run before anything is trained.
"""

from __future__ import annotations

import math

from explore_kit.config import CuriosityConfig, TrainConfig, check_choice
from explore_kit.learn.curiosity import MODULES
from explore_kit.learn.rewards import NORMALIZATIONS

REWARDS = ("extrinsic", "curiosity")
"""The paper's two rewards: Eq. 8 alone, and Eq. 8 + scale * Eq. 9 (reproduce trains both)."""
STUDY_REWARDS = ("coverage", "curiosity+coverage")
"""Beyond the paper (issue 9): Eq. 8 + coverage_scale * the explored m² the step gained, and
the same plus scale * r_int ("curiosity+coverage"). `train` takes them; reproduce does not."""
ALL_REWARDS = REWARDS + STUDY_REWARDS
SELECTIONS = ("validation", "paper")
"""TrainConfig.selection: which weights become best.pt (`explore_kit.learn.selection.Selection`)."""


def check_reward(reward: str, allowed=REWARDS) -> str:
    """The reward setting, or a ValueError naming the allowed ones (by default the paper's
    two; `train` and a population allow ALL_REWARDS)."""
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
    from explore_kit.world.stacking import check_memory

    check_reward(reward, ALL_REWARDS)
    check_choice(config.curiosity.module, MODULES, "curiosity module")
    check_choice(config.curiosity.normalize, NORMALIZATIONS, "intrinsic reward normalisation")
    check_memory(config.memory)
    for name in ("scale", "coverage_scale"):
        value = getattr(config.curiosity, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"CuriosityConfig.{name} must be a positive number, got {value!r}.")


def check_selection(config: TrainConfig) -> None:
    """ValueError in one sentence if the selection rule or its validation numbers are off."""
    check_choice(config.selection, SELECTIONS, "selection")
    if config.selection == "validation" and (config.validation_every <= 0 or config.validation_starts <= 0):
        raise ValueError(f"validation_every and validation_starts must be at least 1, got "
                         f"{config.validation_every} and {config.validation_starts}.")
