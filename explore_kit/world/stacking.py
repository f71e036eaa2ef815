"""Observation memory (`TrainConfig.memory`, issue 9): the Q-network sees the last k scans.

The paper's Q-network sees one scan (k = 1) and so cannot know where it has just been. With
k > 1 its input is the last k scans stacked, oldest first, k x 200 ranges; at the start of an
episode the first scan fills every slot.

- `StudyEnv`: an `ExploreEnv` whose observation is that stack, and which also measures the
  explored area [m²] each step gained (`gain_m2`, the coverage reward of `explore_kit.learn.rewards`).
  Training uses it only for runs that need it; the paper's runs use `ExploreEnv` itself.
- `StackedQPolicy`: a saved k-scan Q-network as a `baselines.Policy`, stacking the scans of
  the test episode itself, so evaluation, compare and reproduce test it like any policy.
- `load_q_policy`: a saved Q-network of any memory as a Policy (k read from its input size).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch

from explore_kit.evaluate.baselines import Policy, QPolicy
from explore_kit.world.env import ExploreEnv


def check_memory(memory) -> int:
    """The memory length, or ValueError in one sentence if it is not a whole number >= 1."""
    if isinstance(memory, bool) or not isinstance(memory, (int, np.integer)) or memory < 1:
        raise ValueError(f"memory (scans the Q-network sees) must be a whole number of at least "
                         f"1, got {memory!r}.")
    return int(memory)


class StudyEnv(ExploreEnv):
    """ExploreEnv with the last `memory` scans as the observation and `gain_m2`, the explored
    area [m²] the last step added (0 after a reset)."""

    def __init__(self, map="map1", config=None, memory: int = 1, render_mode=None):
        super().__init__(map, config, render_mode)
        self.memory = check_memory(memory)
        n = self.config.n_beams
        self.observation_space = gym.spaces.Box(0.0, 1.0, (self.memory * n,), np.float32)
        self._stack = np.ones(self.memory * n, dtype=np.float32)
        self._area_m2 = 0.0
        self.gain_m2 = 0.0

    def reset(self, *, seed=None, options=None):
        scan, info = super().reset(seed=seed, options=options)
        self._stack[:] = np.tile(scan, self.memory)
        self._area_m2, self.gain_m2 = info["coverage_m2"], 0.0
        return self._stack.copy(), info

    def step(self, action):
        scan, reward, terminated, truncated, info = super().step(action)
        n = self.config.n_beams
        self._stack[:-n] = self._stack[n:]
        self._stack[-n:] = scan
        self.gain_m2 = info["coverage_m2"] - self._area_m2
        self._area_m2 = info["coverage_m2"]
        return self._stack.copy(), reward, terminated, truncated, info


class StackedQPolicy(Policy):
    """A Q-network of n_inputs = k x n_beams acting greedily on the last k scans it was given."""

    def __init__(self, net: torch.nn.Module, n_beams: int, name: str = "q-network"):
        if net.n_inputs % n_beams:
            raise ValueError(f"A Q-network of {net.n_inputs} inputs does not see whole "
                             f"{n_beams}-beam scans.")
        self.net, self.n_beams, self.name = net, int(n_beams), name
        self.memory = net.n_inputs // n_beams
        self._stack = None

    def reset(self, seed: int) -> None:
        self._stack = None

    @torch.inference_mode()
    def act(self, obs, pose) -> int:
        obs = np.asarray(obs, dtype=np.float32)
        if self._stack is None:
            self._stack = np.tile(obs, self.memory)
        else:
            self._stack[:-self.n_beams] = self._stack[self.n_beams:]
            self._stack[-self.n_beams:] = obs
        return int(self.net(torch.from_numpy(self._stack)).argmax())


def q_policy(net: torch.nn.Module, n_beams: int, name: str = "q-network") -> Policy:
    """`QPolicy(net)` for a one-scan net (the paper's), a `StackedQPolicy` for a k-scan one."""
    if net.n_inputs == n_beams:
        return QPolicy(net, name=name)
    return StackedQPolicy(net, n_beams, name=name)


def load_q_policy(path, n_beams: int = 200, name: str = "q-network") -> Policy:
    """The Q-network saved in `path` as a Policy, for a run of any memory length.

    FileNotFoundError or ValueError in one sentence (`agent.load_policy`'s) if the file is
    missing or holds no Q-network whose inputs are a whole number of n_beams-range scans.
    """
    from explore_kit.learn.agent import load_policy

    net = load_policy(path, n_inputs=None)
    if net.n_inputs % n_beams:
        load_policy(path, n_inputs=n_beams)  # raises load_policy's sentence about the inputs
    return q_policy(net, n_beams, name)
