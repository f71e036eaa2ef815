"""Policies that do not learn: the yardsticks every learned explorer is measured against.

Every policy here has the same interface as a loaded Q-network wrapped in `QPolicy`:

    policy.reset(seed)              # a new episode (seed: the policy's own randomness, if any)
    action = policy.act(obs, pose)  # obs: 200 ranges in [0, 1]; pose: odometry (x, y, heading)

They see what the robot sees, the scan and its own pose, never the true map.

- `RandomPolicy`: uniformly random actions.
- `SpinPolicy`: always turn left. Under Eq. 8 alone it is optimal (it never collides), and it
  explores only what it sees from where it stands.
- `ReflexPolicy`: drive forward while the front beams are clear, else turn to the roomier side.
"""

from __future__ import annotations

import numpy as np
import torch

from .config import EnvConfig
from .sim import FORWARD, LEFT, RIGHT


class Policy:
    """Scan and odometry pose in, action out. Subclasses override `act` (and `reset`)."""

    name = "policy"

    def reset(self, seed: int) -> None:
        """Start a new episode; `seed` seeds the policy's own randomness, if it has any."""

    def act(self, obs: np.ndarray, pose: tuple[float, float, float]) -> int:
        """The action (0 forward, 1 left, 2 right) for this scan (ranges / max range) and pose
        (x [m], y [m], heading [rad])."""
        raise NotImplementedError


class QPolicy(Policy):
    """A Q-network acting greedily: argmax_a Q(s, a); the pose is not used."""

    def __init__(self, net: torch.nn.Module, name: str = "q-network"):
        self.net, self.name = net, name

    @torch.inference_mode()
    def act(self, obs, pose) -> int:
        return int(self.net(torch.as_tensor(obs, dtype=torch.float32)).argmax())


class RandomPolicy(Policy):
    """Uniformly random actions, from a generator seeded at every reset."""

    name = "random"

    def __init__(self):
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, obs, pose) -> int:
        return int(self.rng.integers(3))


class SpinPolicy(Policy):
    """Always turn left: survives every episode, and sees only what one spot shows."""

    name = "spin"

    def act(self, obs, pose) -> int:
        return LEFT


class ReflexPolicy(Policy):
    """An obstacle avoider in three lines: forward while the front `front_beams` beams are
    clear beyond `clear_m` [m], else turn towards the side whose beams read longer on average.
    """

    name = "reflex"

    def __init__(self, config: EnvConfig | None = None, front_beams: int = 50, clear_m: float = 0.7):
        self.config = config if config is not None else EnvConfig()
        n = self.config.n_beams
        self.front = slice((n - front_beams) // 2, (n + front_beams) // 2)
        self.clear = clear_m / self.config.max_range_m  # in the units of obs
        self.half = n // 2

    def act(self, obs, pose) -> int:
        if obs[self.front].min() > self.clear:
            return FORWARD
        # Beams run from the right (index 0) to the left (index n-1).
        return LEFT if obs[self.half:].mean() > obs[:self.half].mean() else RIGHT
