"""The experience replay memory (ERM, Sec. II-D, IV-A) and the minibatches drawn from it."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch


class Batch(NamedTuple):
    """A minibatch of transitions as torch tensors, B rows each."""

    obs: torch.Tensor
    """S_t, LiDAR ranges in [0, 1], float32 (B, obs_dim)."""
    action: torch.Tensor
    """A_t, action index, int64 (B,)."""
    reward: torch.Tensor
    """R_t+1, reward units, float32 (B,)."""
    next_obs: torch.Tensor
    """S_t+1, float32 (B, obs_dim)."""
    done: torch.Tensor
    """1.0 where S_t+1 is terminal (collision), else 0.0, float32 (B,)."""


class ReplayBuffer:
    """The experience replay memory (ERM, Sec. II-D, IV-A): the last `capacity` transitions.

    Arrays are allocated once; when full, each new transition overwrites the oldest.
    capacity: transitions kept (Table I: 20,000). obs_dim: ranges per scan (200).
    rng: the numpy Generator that draws the minibatch indices.
    """

    def __init__(self, capacity: int, obs_dim: int, rng: np.random.Generator):
        if capacity < 1:
            raise ValueError(f"Replay buffer capacity must be at least 1, got {capacity}.")
        self.capacity, self.obs_dim, self.rng = int(capacity), int(obs_dim), rng
        self.obs = np.zeros((self.capacity, self.obs_dim), dtype=np.float32)
        self.action = np.zeros(self.capacity, dtype=np.int64)
        self.reward = np.zeros(self.capacity, dtype=np.float32)
        self.next_obs = np.zeros((self.capacity, self.obs_dim), dtype=np.float32)
        self.done = np.zeros(self.capacity, dtype=np.float32)
        self.next_index = 0  # where the next transition goes
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action: int, reward: float, next_obs, terminated: bool) -> None:
        """Store one transition (S_t, A_t, R_t+1, S_t+1, done).

        terminated: True only when the episode ended in a terminal state (a collision). An
        episode cut at the step limit is truncated, not terminated: its S_t+1 still has a
        future, so its TD target must bootstrap, and `terminated` must be False.
        """
        i = self.next_index
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.done[i] = float(terminated)
        self.next_index = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def draw(self, batch_size: int) -> np.ndarray:
        """The indices of `batch_size` stored transitions, uniform, with replacement, by `rng`
        (what `sample` takes; a population copies those rows into its stacked batch)."""
        if self.size == 0:
            raise ValueError("Cannot sample from an empty replay buffer: add transitions first.")
        return self.rng.integers(0, self.size, size=batch_size)

    def sample(self, batch_size: int) -> Batch:
        """`batch_size` transitions drawn uniformly, with replacement, by `rng`."""
        index = self.draw(batch_size)
        # Fancy indexing copies, so torch.from_numpy can share those copies without another one.
        return Batch(torch.from_numpy(self.obs[index]), torch.from_numpy(self.action[index]),
                     torch.from_numpy(self.reward[index]), torch.from_numpy(self.next_obs[index]),
                     torch.from_numpy(self.done[index]))

    def _oldest_first(self, n: int | None) -> np.ndarray:
        """The indices of the `n` oldest stored transitions (all when None), oldest first."""
        n = self.size if n is None else n
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 0 < n <= self.size:
            raise ValueError(f"n must be an int between 1 and the {self.size} stored transitions, got {n!r}.")
        start = self.next_index if self.size == self.capacity else 0   # a full buffer wrapped round
        return (start + np.arange(n)) % self.capacity

    def stored(self, n: int | None = None) -> Batch:
        """The stored transitions as one Batch, oldest first, none drawn: all of them, or the `n`
        oldest (a held-out set to score, where `sample` would repeat some and miss others)."""
        index = self._oldest_first(n)
        return Batch(torch.from_numpy(self.obs[index]), torch.from_numpy(self.action[index]),
                     torch.from_numpy(self.reward[index]), torch.from_numpy(self.next_obs[index]),
                     torch.from_numpy(self.done[index]))

    def head(self, n: int, rng: np.random.Generator) -> "ReplayBuffer":
        """A new buffer of capacity `n` holding copies of the `n` oldest stored transitions, its
        minibatches drawn by `rng` (a smaller memory of the same data)."""
        index = self._oldest_first(n)
        small = ReplayBuffer(n, self.obs_dim, rng)
        for name in ("obs", "action", "reward", "next_obs", "done"):
            getattr(small, name)[:] = getattr(self, name)[index]
        small.next_index, small.size = 0, n
        return small

    def state_dict(self) -> dict:
        """The stored transitions and write position, as tensors (for torch.save)."""
        arrays = {name: torch.from_numpy(getattr(self, name).copy())
                  for name in ("obs", "action", "reward", "next_obs", "done")}
        return {**arrays, "next_index": self.next_index, "size": self.size}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        """Restore `state_dict()`; ValueError naming `source` if it does not fit this buffer."""
        expected = {"obs": self.obs.shape, "action": self.action.shape, "reward": self.reward.shape,
                    "next_obs": self.next_obs.shape, "done": self.done.shape}
        for name, shape in expected.items():
            value = state.get(name) if isinstance(state, dict) else None
            if not isinstance(value, torch.Tensor) or tuple(value.shape) != shape:
                raise ValueError(f"{source} holds no replay buffer of capacity {self.capacity} "
                                 f"and obs_dim {self.obs_dim}: key '{name}' should have shape "
                                 f"{shape}.")
        for name in expected:
            getattr(self, name)[:] = state[name].numpy()
        self.next_index, self.size = int(state["next_index"]), int(state["size"])
