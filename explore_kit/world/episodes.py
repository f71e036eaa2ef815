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
    """steps, collided, explored_m2, explored_frac and explored_m2_at_<milestone>, free_m2
    (the columns of a result CSV)."""
    curve_m2: np.ndarray
    """Explored area [m²] after each step 0..max_steps, float32; held at its last value
    after the episode ended."""
    return_extrinsic: float = 0.0
    """The episode's summed env reward (Eq. 8), in reward units."""


class StepRecording:
    """An episode's steps sent to a recorder (`explore_kit.show.recording.Recorder`, or any
    object with its `set_lidar` and `log_step`): the reset pose, then every step's pose, scan
    and reward, the explored cells only when they changed."""

    def __init__(self, recorder, env, episode: int = 0, root: str = ""):
        self.recorder, self.env, self.episode, self.root = recorder, env, episode, root
        # The recorder turns ranges into world-frame hits itself, a batch at a time.
        recorder.set_lidar(env.world.beam_angles, env.config.max_range_m)
        recorder.log_step(episode=episode, step=0, pose=env.pose, ranges=env.ranges,
                          scan_xy=None, explored=env.coverage.explored,
                          reward_extrinsic=0.0, reward_intrinsic=0.0, root=root)
        self.seen_logged = env.coverage.n_seen

    def log(self, step: int, reward_extrinsic: float, reward_intrinsic: float = 0.0) -> None:
        """One step after the env stepped: step number, its rewards (reward units)."""
        env, explored = self.env, None
        if env.coverage.n_seen != self.seen_logged:
            explored, self.seen_logged = env.coverage.explored, env.coverage.n_seen
        self.recorder.log_step(episode=self.episode, step=step, pose=env.pose, ranges=env.ranges,
                               scan_xy=None, explored=explored, reward_extrinsic=reward_extrinsic,
                               reward_intrinsic=reward_intrinsic, root=self.root)


def run_test_episode(env, policy, start, seed: int = 0, recorder=None, episode: int = 0,
                     root: str = "") -> EpisodeResult:
    """Play one greedy episode of `policy` (a `Policy`) from `start` = (x, y, heading).

    Nothing learns; `seed` goes to `policy.reset` (only a random policy uses it). With a
    recorder every step is logged (`StepRecording`) as episode `episode` under `root`.
    """
    obs, info = env.reset(options={"pose": tuple(float(v) for v in start)})
    policy.reset(seed)
    recording = StepRecording(recorder, env, episode, root) if recorder is not None else None
    max_steps = env.config.max_steps
    curve = np.empty(max_steps + 1, dtype=np.float32)
    curve[0] = info["coverage_m2"]
    return_extrinsic = 0.0
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs, info["pose"]))
        return_extrinsic += reward
        curve[info["step"]] = info["coverage_m2"]
        if recording is not None:
            recording.log(info["step"], reward)
        done = terminated or truncated
    steps = info["step"]
    curve[steps + 1:] = curve[steps]
    free_m2 = env.coverage.n_free * env.map.resolution_m**2
    row = {"steps": steps, "collided": bool(info["collided"]),
           "explored_m2": float(info["coverage_m2"]), "explored_frac": float(info["coverage"])}
    for m in MILESTONES:
        row[f"explored_m2_at_{m}"] = float(curve[min(m, max_steps)])
    row["free_m2"] = free_m2
    return EpisodeResult(row, curve, float(return_extrinsic))
