"""The study's reward options beyond the paper (issue 9): intrinsic-reward normalisation and
the coverage reward.

- `RunningMeanStd`: a running mean and variance, updated one value at a time.
- `IntrinsicNormalizer` (`CuriosityConfig.normalize`): Burda et al. (2019) divide the
  intrinsic reward by a running standard deviation of the *intrinsic return*, the discounted
  sum R <- gamma * R + r_int kept across episode ends (curiosity is not episodic). "std" does
  exactly that; "centred" also subtracts the running mean of r_int, so a transition as
  familiar as the average pays a negative reward. The paper's raw r_int is never negative and a
  collision ends the episode, so it pays for surviving (docs/study.md, "The curiosity study"); a
  centred reward does not.
- The coverage reward (rewards "coverage" and "curiosity+coverage"): the explored area [m²]
  gained by the step, as Chaplot et al. (2020, Active Neural SLAM) pay their explorer, times
  `CuriosityConfig.coverage_scale`, on top of Eq. 8's -100 on collision. The env measures it
  (`memory.StudyEnv.gain_m2`).
"""

from __future__ import annotations

import math

import torch

from explore_kit.config import check_choice

NORMALIZATIONS = ("none", "std", "centred")


class RunningMeanStd:
    """Mean and variance of every value seen so far (Chan et al.'s parallel update, one value
    at a time), starting as OpenAI baselines' does: mean 0, variance 1, count 1e-4, so the
    first values are divided by something finite."""

    def __init__(self):
        self.mean, self.var, self.count = 0.0, 1.0, 1e-4

    def update(self, value: float) -> None:
        count = self.count + 1.0
        delta = value - self.mean
        self.mean += delta / count
        self.var = (self.var * self.count + delta * delta * self.count / count) / count
        self.count = count

    @property
    def std(self) -> float:
        return math.sqrt(self.var)

    def state(self) -> list[float]:
        return [self.mean, self.var, self.count]

    def load(self, state) -> None:
        self.mean, self.var, self.count = (float(v) for v in state)


class IntrinsicNormalizer:
    """r_int -> r_int / std(R_int) ("std") or (r_int - mean(r_int)) / std(R_int) ("centred").

    gamma: the discount of the intrinsic return (the agent's, 0.99). `__call__(r)` takes one
    new transition's reward, updates the statistics and returns it normalised; `normalize`
    normalises without updating (a relabelled batch: its rewards were counted when collected).
    """

    EPS = 1e-8

    def __init__(self, kind: str, gamma: float):
        self.kind = check_choice(kind, NORMALIZATIONS[1:], "intrinsic reward normalisation")
        self.gamma = float(gamma)
        self.ret = 0.0  # the running discounted intrinsic return R
        self.returns, self.rewards = RunningMeanStd(), RunningMeanStd()

    def observe(self, r_int: float) -> None:
        """Count one new transition's intrinsic reward in the statistics."""
        self.ret = self.gamma * self.ret + r_int
        self.returns.update(self.ret)
        self.rewards.update(r_int)

    def normalize(self, r_int):
        """A float or a tensor of rewards, normalised with the statistics as they are."""
        centre = self.rewards.mean if self.kind == "centred" else 0.0
        return (r_int - centre) / (self.returns.std + self.EPS)

    def __call__(self, r_int: float) -> float:
        self.observe(r_int)
        return float(self.normalize(r_int))

    def state_dict(self) -> dict:
        return {"kind": self.kind, "ret": self.ret, "returns": self.returns.state(),
                "rewards": self.rewards.state()}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        if not isinstance(state, dict) or state.get("kind") != self.kind:
            found = state.get("kind") if isinstance(state, dict) else None
            raise ValueError(f"{source} holds no {self.kind!r} intrinsic-reward normaliser "
                             f"(found {found!r}).")
        self.ret = float(state["ret"])
        self.returns.load(state["returns"])
        self.rewards.load(state["rewards"])


def batch_normalize(normalizer: IntrinsicNormalizer | None, r_int: torch.Tensor) -> torch.Tensor:
    """A batch of intrinsic rewards normalised (None: as they are), float32."""
    r_int = r_int.to(torch.float32)
    return r_int if normalizer is None else normalizer.normalize(r_int).to(torch.float32)
