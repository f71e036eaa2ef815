"""`ExploreEnv`: the paper's exploration task as a gymnasium environment (Sec. III-B to III-D).

Observation: the 200 LiDAR ranges divided by the maximum range, float32 in [0, 1] (S_t).
Actions: 0 forward, 1 rotate left, 2 rotate right (Sec. III-C).
Reward: Eq. 8, -100 on collision and 0 otherwise; a collision ends the episode.
World: the config's `EnvConfig.sim`, "pybullet" (the default, the kit's physics) or "twin"
(the numba twin of explore_kit.world.twin, one robot of a TwinWorld behind the same
observation, reward, termination and info); ExploreEnv's own `sim` argument, when given,
overrides it (and env.config.sim then says what runs). Where pybullet cannot be imported (it
has wheels for Linux x86-64 only) an env given no `sim` argument runs on the twin, said once
per process (`config.default_sim`); an explicit sim="pybullet" is refused in one sentence.
A run (learn.episode.make_env, the validation and test envs) always passes its config's
sim explicitly, so a run's config.json says the world it ran in. The batched twin, K robots
in one env, is explore_kit.world.vector_env.TwinVectorEnv.
"""

from __future__ import annotations

import math
from dataclasses import replace

import gymnasium as gym
import numpy as np

# SIMS (the worlds an env can run on) and TWIN_FALLBACK are the config's, imported here too.
from explore_kit.config import SIMS, TWIN_FALLBACK, EnvConfig, default_sim  # noqa: F401
from explore_kit.world.coverage import CoverageGrid
from explore_kit.world.maps import OccupancyMap, check_start, load_map, resolve_map_path, world_to_cell
from explore_kit.world.sim import (World, beam_angles_rad, beam_endpoints, has_pybullet,
                                   require_pybullet)

BEFORE_RESET = "Cannot call env.step() before calling env.reset()"
"""gymnasium's own words (the OrderEnforcing wrapper's ResetNeeded)."""


def check_sim(sim) -> str:
    """`sim` if it is one of SIMS, else a ValueError in one sentence."""
    if sim not in SIMS:
        raise ValueError(f"sim must be 'pybullet' or 'twin', got {sim!r}.")
    return sim


def import_twin_world():
    """The TwinWorld class, or an ImportError in one sentence if numba is missing."""
    try:
        import numba  # noqa: F401  (the twin's kernel is compiled by numba)
    except ImportError as err:
        raise ImportError("sim='twin' needs numba, which is not installed "
                          "(pip install numba, or use sim='pybullet').") from err
    from explore_kit.world.twin.world import TwinWorld

    return TwinWorld


class TwinRobot:
    """Robot 0 of a one-robot TwinWorld behind the methods of World that ExploreEnv calls
    (reset_robot, step, in_collision, pose, scan, close, robot, beam_angles)."""

    def __init__(self, occ_map: OccupancyMap, config: EnvConfig):
        self.twin = import_twin_world()(occ_map, config, 1)
        self.robot = self.twin.robot
        self.beam_angles = beam_angles_rad(config)
        self._action = np.zeros(1, dtype=np.int64)

    def reset_robot(self, x: float, y: float, heading: float) -> None:
        """At rest at the pose; the twin scans and marks its explored cells from there."""
        self.twin.reset(np.array([[x, y, heading]], dtype=np.float64))

    def step(self, action: int) -> None:
        self._action[0] = action
        self.twin.step(self._action)

    def in_collision(self) -> bool:
        return bool(self.twin.collided[0])

    def pose(self) -> tuple[float, float, float]:
        x, y, heading = self.twin.states[0, :3]
        return float(x), float(y), float(heading)

    def scan(self, pose=None) -> np.ndarray:
        """The scan the twin cast at its own pose in the last reset or step (`pose`, the
        env's copy of that pose, is not used)."""
        return self.twin.ranges[0].copy()

    def close(self) -> None:
        pass


class TwinCoverage:
    """CoverageGrid's reading side for a TwinRobot: the twin marks the cells itself in
    reset and step, so reset and update only read."""

    def __init__(self, robot: TwinRobot):
        self.twin = robot.twin
        self.n_free = int(self.twin.n_free[0])
        self._cell_m2 = self.twin.maps[0].resolution_m**2

    def reset(self) -> None:
        pass

    def update(self, pose, ranges) -> float:
        return self.fraction

    @property
    def n_seen(self) -> int:
        return int(self.twin.n_seen[0])

    @property
    def fraction(self) -> float:
        return self.n_seen / self.n_free

    @property
    def area_m2(self) -> float:
        return self.n_seen * self._cell_m2

    @property
    def explored(self) -> np.ndarray:
        return self.twin.explored(0)


def extrinsic_reward(collided: bool, config: EnvConfig) -> float:
    """Eq. 8: R_ext = -100 if the robot collided, else 0."""
    return config.collision_reward if collided else 0.0


def check_action(action) -> int:
    """The action as a Python int, or a ValueError if it is not one of 0, 1, 2."""
    if isinstance(action, np.ndarray) and action.shape == ():
        action = action.item()
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        raise ValueError(f"Action must be an integer 0 (forward), 1 (left) or 2 (right), got {action!r}.")
    if not 0 <= action <= 2:
        raise ValueError(f"Action must be 0 (forward), 1 (left) or 2 (right), got {action}.")
    return int(action)


class ExploreEnv(gym.Env):
    """A differential-drive robot with a 200-beam LiDAR exploring an occupancy map.

    `map` is a built-in name ("map1", "map2", "real/tb3_sandbox", ...), a YAML path or an
    OccupancyMap. `info` of reset and step holds `pose` (x [m], y [m], heading [rad]),
    `collided`, `coverage` (explored fraction of free cells), `coverage_m2` and `step`.
    `reset(options={"pose": (x, y, heading)})` starts from a given pose. `step` before the
    first `reset`, or after an episode ended (terminated or truncated), raises
    gymnasium.error.ResetNeeded. The map's `start` is checked against the robot's body and
    config.start_clearance_m (`maps.check_start`) the first time an episode starts from it.
    `sim=None` is config.sim (EnvConfig's default "pybullet"), or "twin" where pybullet does
    not import (`default_sim`); a given `sim` overrides config.sim.
    `sim="twin"` runs the robot in the numba twin (a TwinWorld of one robot; its map and
    config must be representable, `twin.check_representable`; no "human" render mode).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, map: str | OccupancyMap = "map1", config: EnvConfig | None = None,
                 render_mode: str | None = None, sim: str | None = None):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}.")
        self.config = config if config is not None else EnvConfig()
        if sim is None:
            sim = self.config.sim
            if sim == "pybullet" and not has_pybullet():
                sim = default_sim()  # the twin, said once per process
        sim = self.sim = check_sim(sim)
        if sim != self.config.sim:
            self.config = replace(self.config, sim=sim)
        if sim == "pybullet":
            require_pybullet()  # an ImportError in one sentence where pybullet is missing
        if sim == "twin" and render_mode == "human":
            raise ValueError("render_mode='human' opens pybullet's window, which sim='twin' does "
                             "not have: use render_mode='rgb_array'.")
        self.map = load_map(map)
        self._map_source = (f"Map '{self.map.name}'" if isinstance(map, OccupancyMap)
                            else f"Map file '{resolve_map_path(map)}'")
        self._start_checked = False
        self._reset_needed: str | None = BEFORE_RESET  # why step() is refused, or None
        self.render_mode = render_mode
        if sim == "twin":
            self.world = TwinRobot(self.map, self.config)
            self.coverage = TwinCoverage(self.world)
        else:
            self.world = World(self.map, self.config, gui=render_mode == "human")
            self.coverage = CoverageGrid(self.map, self.world.beam_angles, self.config.max_range_m)
        self.observation_space = gym.spaces.Box(0.0, 1.0, (self.config.n_beams,), np.float32)
        self.action_space = gym.spaces.Discrete(3)
        self.steps = 0
        self.pose = (0.0, 0.0, 0.0)
        self.ranges = np.ones(self.config.n_beams, dtype=np.float32)
        self.collided = False

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self._reset_needed = BEFORE_RESET  # until this reset has finished
        super().reset(seed=seed)
        pose = (options or {}).get("pose")
        if pose is None:
            if self.config.random_start or self.map.start is None:
                pose = self.map.sample_free_pose(self.np_random, self.config.start_clearance_m)
            else:
                if not self._start_checked:
                    robot = self.world.robot
                    check_start(self.map, robot.body_length_m, robot.body_width_m,
                                self.config.start_clearance_m, self._map_source)
                    self._start_checked = True
                pose = self.map.start
        self.world.reset_robot(*pose)
        self.steps = 0
        self.collided = False
        self.coverage.reset()
        self._observe()
        self._reset_needed = None
        return self.ranges.copy(), self._info()

    def step(self, action):
        if self._reset_needed is not None:
            raise gym.error.ResetNeeded(self._reset_needed)
        self.world.step(check_action(action))
        self.steps += 1
        self.collided = self.world.in_collision()
        self._observe()
        reward = extrinsic_reward(self.collided, self.config)
        terminated = self.collided
        truncated = not terminated and self.steps >= self.config.max_steps
        if terminated or truncated:
            end = (f"a collision at step {self.steps}" if terminated
                   else f"truncated at max_steps={self.config.max_steps}")
            self._reset_needed = (f"Cannot call env.step() after the episode ended ({end}): "
                                  f"call env.reset() first")
        return self.ranges.copy(), reward, terminated, truncated, self._info()

    def _observe(self) -> None:
        """Read the pose, cast the LiDAR and update the explored area."""
        self.pose = self.world.pose()
        self.ranges = self.world.scan(self.pose)
        self.coverage.update(self.pose, self.ranges)

    def _info(self) -> dict:
        return {
            "pose": self.pose,
            "collided": self.collided,
            "coverage": self.coverage.fraction,
            "coverage_m2": self.coverage.area_m2,
            "step": self.steps,
        }

    def scan_points(self) -> np.ndarray:
        """World (x, y) [m] of the current scan's hits, float32 (n_hits, 2); misses left out."""
        hit = self.ranges < 1.0
        dist = self.ranges[hit] * self.config.max_range_m
        return np.stack(beam_endpoints(self.pose, self.world.beam_angles[hit], dist),
                        axis=1).astype(np.float32)

    def render(self):
        """Top-down RGB image (uint8, rows x cols x 3) in "rgb_array" mode; None otherwise."""
        if self.render_mode != "rgb_array":
            return None
        return top_down_image(self.map, self.coverage.explored, self.pose, self.scan_points())

    def close(self):
        self.world.close()


def top_down_image(occ_map: OccupancyMap, explored: np.ndarray, pose, scan_xy: np.ndarray,
                   max_side_px: int = 480) -> np.ndarray:
    """Draw walls (dark), explored cells (light blue), scan hits (red) and the robot (green)."""
    rows, cols = occ_map.shape
    scale = max(1, max_side_px // max(rows, cols))
    img = np.full((rows, cols, 3), 255, dtype=np.uint8)
    img[explored] = (190, 220, 255)
    img[occ_map.occupied] = (40, 40, 40)
    img = img.repeat(scale, axis=0).repeat(scale, axis=1)
    px_per_m = scale / occ_map.resolution_m

    def to_px(x, y):
        """(row, col) of the image pixels holding world points [m]: cells `scale` times finer."""
        v, u = world_to_cell(x, y, occ_map.origin_m, occ_map.resolution_m / scale, rows * scale)
        return np.clip(v, 0, rows * scale - 1), np.clip(u, 0, cols * scale - 1)

    if len(scan_xy):
        v, u = to_px(scan_xy[:, 0], scan_xy[:, 1])
        img[v, u] = (220, 30, 30)
    x, y, heading = pose
    radius_px = max(2, int(0.22 * px_per_m))
    t = np.linspace(0, 2 * math.pi, 60)
    for r in range(radius_px + 1):
        v, u = to_px(x + r / px_per_m * np.cos(t), y + r / px_per_m * np.sin(t))
        img[v, u] = (30, 160, 60)
    along = np.linspace(0, 0.4, 30)
    v, u = to_px(x + along * math.cos(heading), y + along * math.sin(heading))
    img[v, u] = (0, 0, 0)
    return img
