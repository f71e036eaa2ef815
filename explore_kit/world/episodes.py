"""One test episode: the Policy interface every tested explorer has, and the episode runner.

    policy.reset(seed)              # a new episode (seed: the policy's own randomness, if any)
    action = policy.act(obs, pose)  # obs: 200 ranges in [0, 1]; pose: odometry (x, y, heading)

What an episode measures (`run_test_episode`): its steps, whether it collided, the explored
area [m²] and fraction at the end and at steps 50, 100, 200 and 400 (an episode that ended
earlier keeps its last value), and the whole coverage curve, one value per step. Nothing here
knows networks: a Q-network becomes a Policy in `explore_kit.learn.policies`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MILESTONES = (50, 100, 200, 400)
"""Steps at which the explored area is reported."""


class Policy:
    """Scan and odometry pose in, action out. Subclasses override `act` (and `reset`)."""

    name = "policy"

    def reset(self, seed: int) -> None:
        """Start a new episode; `seed` seeds the policy's own randomness, if it has any."""

    def act(self, obs: np.ndarray, pose: tuple[float, float, float]) -> int:
        """The action (0 forward, 1 left, 2 right) for this scan (ranges / max range) and pose
        (x [m], y [m], heading [rad])."""
        raise NotImplementedError



@dataclass
class EpisodeResult:
    """What one test episode measured."""

    row: dict
    """steps, collided, explored_m2, explored_frac and explored_m2_at_<milestone>."""
    curve_m2: np.ndarray
    """Explored area [m²] after each step 0..max_steps, float32; held at its last value
    after the episode ended."""


def run_test_episode(env, policy, start, seed: int = 0) -> EpisodeResult:
    """Play one greedy episode of `policy` (a `Policy`) from `start` = (x, y, heading).

    Nothing learns; `seed` goes to `policy.reset` (only a random policy uses it).
    """
    obs, info = env.reset(options={"pose": tuple(float(v) for v in start)})
    policy.reset(seed)
    max_steps = env.config.max_steps
    curve = np.empty(max_steps + 1, dtype=np.float32)
    curve[0] = info["coverage_m2"]
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.act(obs, info["pose"]))
        curve[info["step"]] = info["coverage_m2"]
        done = terminated or truncated
    steps = info["step"]
    curve[steps + 1:] = curve[steps]
    free_m2 = env.coverage.n_free * env.map.resolution_m**2
    row = {"steps": steps, "collided": bool(info["collided"]),
           "explored_m2": float(info["coverage_m2"]), "explored_frac": float(info["coverage"])}
    for m in MILESTONES:
        row[f"explored_m2_at_{m}"] = float(curve[min(m, max_steps)])
    row["free_m2"] = free_m2
    return EpisodeResult(row, curve)
