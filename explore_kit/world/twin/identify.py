"""Recording pybullet's robot and measuring the twin's motion against it.

`record_transitions` drives ExploreEnv's World with a policy and logs, per env step, the
state before and after (pose, velocities, wheel speeds, and the parts the twin leaves out:
height, roll, pitch and their rates); `one_step_errors` and `horizon_errors` put the twin in
pybullet's state and compare the poses; `fit_motion` fits motion.substep's parameters to
rollouts (scripts/identify_twin.py runs it all). `hidden_state_spread` measures how far
pybullet's next pose depends on what a planar state leaves out: the floor under any planar
twin's one-step error.
"""

from __future__ import annotations

import math

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.world.env import ExploreEnv
from explore_kit.world.sim import p  # None where pybullet is missing: recording needs it
from explore_kit.world.twin.motion import step_many

SETTLE_STEPS = 12
"""World.reset_robot puts the base's centre of mass at z = 0, 0.17 m under its resting
height: the robot rises out of the floor during about the first ten steps of every
episode, which the planar twin does not model. Transitions before this step are left out
of the comparisons [steps]."""

STATE_COLUMNS = ("x", "y", "heading", "vx", "vy", "yaw_rate", "wheel_left", "wheel_right",
                 "z", "roll", "pitch", "vz", "roll_rate", "pitch_rate")
"""Columns of a recorded state: the twin's eight (motion.N_STATE), then what it omits."""


def pybullet_state(world) -> list[float]:
    """The robot's state in a sim.World, STATE_COLUMNS (m, rad, m/s, rad/s; world frame)."""
    cid, body = world.client, world.robot_id
    (x, y, z), quat = p.getBasePositionAndOrientation(body, physicsClientId=cid)
    roll, pitch, yaw = p.getEulerFromQuaternion(quat)
    v, om = p.getBaseVelocity(body, physicsClientId=cid)
    wl, wr = (p.getJointState(body, j, physicsClientId=cid)[1] for j in world.wheel_joints)
    return [x, y, yaw, v[0], v[1], om[2], wl, wr, z, roll, pitch, v[2], om[0], om[1]]


class ReflexRule:
    """baselines.ReflexPolicy's rule (forward while the 50 front beams are clear beyond
    0.7 m, else turn to the side that reads longer), here so the world layer needs none."""

    def __init__(self, config: EnvConfig):
        n = config.n_beams
        self.front = slice((n - 50) // 2, (n + 50) // 2)
        self.clear = 0.7 / config.max_range_m
        self.half = n // 2

    def reset(self, seed: int) -> None:
        pass

    def act(self, obs, pose) -> int:
        if obs[self.front].min() > self.clear:
            return 0
        return 1 if obs[self.half:].mean() > obs[:self.half].mean() else 2


class RandomRule:
    """Uniformly random actions, seeded at every reset."""

    def __init__(self, config: EnvConfig | None = None):
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, obs, pose) -> int:
        return int(self.rng.integers(3))


def record_transitions(policy, map_name: str, episodes: int, seed: int,
                       max_steps: int = 400) -> dict:
    """Run `episodes` episodes of ExploreEnv (random starts from `seed`) with `policy`
    (reset(seed), act(obs, pose)); returns arrays s, s2 (n, 14) (STATE_COLUMNS before and
    after each step), a (n,) actions, c (n,) collided, t (n,) step in episode, ep (n,)."""
    config = EnvConfig(random_start=True, max_steps=max_steps)
    env = ExploreEnv(map_name, config)
    rows = {k: [] for k in ("s", "a", "s2", "c", "t", "ep")}
    try:
        for ep in range(episodes):
            obs, info = env.reset(seed=seed * 1000 + ep)
            policy.reset(seed * 1000 + ep)
            state, t = pybullet_state(env.world), 0
            while True:
                action = policy.act(obs, info["pose"])
                obs, _, terminated, truncated, info = env.step(action)
                after = pybullet_state(env.world)
                for key, value in zip(rows, (state, action, after, info["collided"], t, ep)):
                    rows[key].append(value)
                state, t = after, t + 1
                if terminated or truncated:
                    break
    finally:
        env.close()
    return {k: np.array(v) for k, v in rows.items()}


def _twin_args(config: EnvConfig):
    return config.wheel_speed_rad_s, config.control_period_s / config.substeps, config.substeps


def settled(data: dict) -> np.ndarray:
    """bool (n,): the transitions the twin is compared on: past SETTLE_STEPS, no contact."""
    return (data["t"] >= SETTLE_STEPS) & ~data["c"].astype(bool)


def one_step_errors(data: dict, params, config: EnvConfig | None = None):
    """(position error [m], heading error [rad]) (n,) of one twin step from pybullet's state
    before each settled transition against pybullet's pose after it."""
    config = config if config is not None else EnvConfig()
    keep = settled(data)
    before = np.ascontiguousarray(data["s"][keep, :8], dtype=np.float64)
    pred = step_many(before, data["a"][keep].astype(np.int64), *_twin_args_with(params, config))
    after = data["s2"][keep]
    return (np.hypot(pred[:, 0] - after[:, 0], pred[:, 1] - after[:, 1]),
            np.abs(_wrap(pred[:, 2] - after[:, 2])))


def _twin_args_with(params, config):
    wheel, dt, n_sub = _twin_args(config)
    return wheel, np.asarray(params, dtype=np.float64), dt, n_sub


def horizon_segments(data: dict, horizon: int, stride: int):
    """(start states (n, 8), actions (n, horizon), pybullet poses after each step
    (n, horizon, 3)) of every settled, contact-free run of `horizon` steps, one every
    `stride` steps of an episode."""
    starts, actions, poses = [], [], []
    for ep in np.unique(data["ep"]):
        idx = np.flatnonzero(data["ep"] == ep)
        for first in range(SETTLE_STEPS, len(idx) - horizon + 1, stride):
            seg = idx[first:first + horizon]
            if data["c"][seg].any():
                continue
            starts.append(data["s"][seg[0], :8])
            actions.append(data["a"][seg])
            poses.append(data["s2"][seg, :3])
    if not starts:
        return np.zeros((0, 8)), np.zeros((0, horizon), dtype=np.int64), np.zeros((0, horizon, 3))
    return (np.array(starts, dtype=np.float64), np.array(actions, dtype=np.int64),
            np.array(poses))


def rollout(starts, actions, params, config: EnvConfig | None = None) -> np.ndarray:
    """Twin poses (n, horizon, 3) after each step from `starts` under `actions`."""
    config = config if config is not None else EnvConfig()
    state = np.ascontiguousarray(starts, dtype=np.float64)
    out = np.empty(actions.shape + (3,))
    for k in range(actions.shape[1]):
        state = step_many(state, np.ascontiguousarray(actions[:, k]), *_twin_args_with(params, config))
        out[:, k] = state[:, :3]
    return out


def horizon_errors(data: dict, params, horizon: int, stride: int, config=None):
    """(position error [m], heading error [rad]) (n, horizon) of twin rollouts from
    pybullet's state against pybullet's poses (horizon_segments)."""
    starts, actions, poses = horizon_segments(data, horizon, stride)
    pred = rollout(starts, actions, params, config)
    return (np.hypot(pred[..., 0] - poses[..., 0], pred[..., 1] - poses[..., 1]),
            np.abs(_wrap(pred[..., 2] - poses[..., 2])))


def fit_motion(data: dict, initial, horizon: int = 10, stride: int = 3, config=None):
    """motion parameters (the first six and P_GRIP_BRAKE of `initial` free) minimising the
    pose errors of `horizon`-step rollouts (soft-L1: mm, and 5 x deg), weighted 1/sqrt(step)."""
    from scipy.optimize import least_squares

    initial = np.asarray(initial, dtype=np.float64)
    free = np.r_[0:6, 8]
    starts, actions, poses = horizon_segments(data, horizon, stride)
    weight = 1.0 / np.sqrt(np.arange(1, horizon + 1))[None, :]

    def residuals(q):
        params = initial.copy()
        params[free] = q
        pred = rollout(starts, actions, params, config)
        err = pred - poses
        err[..., 2] = _wrap(err[..., 2])
        return np.concatenate([(err[..., 0] * weight).ravel() * 1e3, (err[..., 1] * weight).ravel() * 1e3,
                               (np.degrees(err[..., 2]) * weight).ravel() * 5])

    q0 = initial[free]
    res = least_squares(residuals, q0, loss="soft_l1", f_scale=3.0, x_scale=np.abs(q0) + 0.1)
    params = initial.copy()
    params[free] = res.x
    return params


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def summary(pos_m, heading_rad) -> dict:
    """Median and 95th percentile of position [mm] and heading [deg] errors."""
    pos, deg = np.asarray(pos_m) * 1e3, np.degrees(heading_rad)
    return {"n": int(pos.size), "median_mm": float(np.median(pos)), "p95_mm": float(np.percentile(pos, 95)),
            "median_deg": float(np.median(deg)), "p95_deg": float(np.percentile(deg, 95))}


def episode_errors(data: dict, params, episode: int, config=None):
    """(position error [m], heading error [rad]) after each step of one twin rollout over a
    whole recorded episode, from pybullet's state at SETTLE_STEPS onwards (until the episode
    ends, 400 steps at most): how the twin drifts from pybullet over an episode."""
    idx = np.flatnonzero(data["ep"] == episode)[SETTLE_STEPS:]
    starts = data["s"][idx[:1], :8]
    pred = rollout(starts, data["a"][idx][None, :].astype(np.int64), params, config)[0]
    truth = data["s2"][idx, :3]
    return (np.hypot(pred[:, 0] - truth[:, 0], pred[:, 1] - truth[:, 1]),
            np.abs(_wrap(pred[:, 2] - truth[:, 2])))


def _put_hidden(world, planar, hidden) -> None:
    """Set the robot to `planar`'s x, y, heading, velocities (STATE_COLUMNS 0-5) with
    `hidden`'s height, roll, pitch, vertical speed and roll and pitch rates (columns 8-13,
    the rates turned by the heading difference), the wheels as they are."""
    x, y, yaw, vx, vy, om = planar[:6]
    z, roll, pitch, vz, wx, wy = hidden[8:14]
    turn = yaw - hidden[2]
    c, s = math.cos(turn), math.sin(turn)
    cid, body = world.client, world.robot_id
    p.resetBasePositionAndOrientation(body, [x, y, z], p.getQuaternionFromEuler([roll, pitch, yaw]),
                                      physicsClientId=cid)
    p.resetBaseVelocity(body, [vx, vy, vz], [c * wx - s * wy, s * wx + c * wy, om], physicsClientId=cid)


def hidden_state_spread(policy, map_name: str = "map1", episodes: int = 25, seed: int = 500,
                        draws: int = 8, max_samples: int = 600, max_steps: int = 400) -> dict:
    """How much of pybullet's one-step motion a planar state cannot know.

    From each settled state of `episodes` episodes of `policy` (pybullet's whole state saved),
    the step under the same action is taken again `draws` times, each with the planar state
    (pose, velocities, wheel speeds) kept and the rest (height, roll, pitch, their rates) put
    to that of another recorded state, drawn at random. The mean of those next poses is a
    planar model's best guess when the rest is unknown (drawn from all recorded states, not
    from those that share the planar state: an estimate of the floor, not a proof); its error
    against pybullet's own next pose is what no planar twin can remove at that state.
    Returns {"pos_m", "heading_rad"} (n,) and "procedure_m": the largest position change
    [m] of the same step retaken with the state put back to its own values (0: putting a
    state back changes nothing)."""
    config = EnvConfig(random_start=True, max_steps=max_steps)
    env = ExploreEnv(map_name, config)
    world, cid = env.world, env.world.client
    rng = np.random.default_rng(seed)
    saved, states = [], []
    try:
        for ep in range(episodes):
            obs, info = env.reset(seed=seed + ep)
            policy.reset(seed + ep)
            for t in range(max_steps):
                action = policy.act(obs, info["pose"])
                if t >= SETTLE_STEPS:
                    state = pybullet_state(world)
                    states.append(state)  # every settled state joins the pool of hidden parts
                    if len(saved) < max_samples:  # the first max_samples are retaken
                        saved.append((p.saveState(physicsClientId=cid), state, action))
                obs, _, terminated, truncated, info = env.step(action)
                if terminated or truncated or info["collided"]:
                    break

        def next_pose(state_id, planar, action, hidden):
            p.restoreState(state_id, physicsClientId=cid)
            if hidden is not None:
                _put_hidden(world, planar, hidden)
            world.step(action)
            return np.array(world.pose())

        pos, heading, procedure = [], [], 0.0
        for state_id, planar, action in saved:
            truth = next_pose(state_id, planar, action, None)
            again = next_pose(state_id, planar, action, planar)
            procedure = max(procedure, float(np.hypot(*(again[:2] - truth[:2]))))
            guesses = np.array([next_pose(state_id, planar, action, states[j])
                                for j in rng.integers(len(states), size=draws)])
            mean_heading = math.atan2(np.sin(guesses[:, 2]).mean(), np.cos(guesses[:, 2]).mean())
            pos.append(float(np.hypot(*(guesses[:, :2].mean(0) - truth[:2]))))
            heading.append(abs(float(_wrap(truth[2] - mean_heading))))
            p.removeState(state_id, physicsClientId=cid)  # saved states hold memory until removed
    finally:
        env.close()
    return {"pos_m": np.array(pos), "heading_rad": np.array(heading), "procedure_m": procedure}
