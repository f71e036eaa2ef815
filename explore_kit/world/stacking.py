"""Observation memory (`TrainConfig.memory`, issue 9): the Q-network sees the last k scans.

The paper's Q-network sees one scan (k = 1) and so cannot know where it has just been. With
k > 1 its input is the last k scans stacked, oldest first, k x 200 ranges; at the start of an
episode the first scan fills every slot.

- `StudyEnv`: an `ExploreEnv` whose observation is that stack, and which also measures the
  explored area [m²] each step gained (`gain_m2`, the coverage reward of `explore_kit.learn.rewards`).
  Training uses it only for runs that need it; the paper's runs use `ExploreEnv` itself.

A k-scan Q-network acts as a Policy through `explore_kit.learn.policies.StackedQPolicy`.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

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
