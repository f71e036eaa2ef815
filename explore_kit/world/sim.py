"""The pybullet world: walls from an OccupancyMap, a differential-drive robot, its LiDAR.

Every pybullet call passes the world's own `physicsClientId`, so several worlds (one per
env) live side by side in one process. The robot's three actions are wheel velocities as in
Sec. III-C of the paper: forward (v, v), left (0, v), right (v, 0).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from importlib import resources

import numpy as np

try:
    import pybullet as p
except ImportError:  # no wheel for this platform: the kit runs on the twin (world.env)
    p = None

from explore_kit.config import EnvConfig
from explore_kit.world.maps import OccupancyMap, merge_into_rectangles

PYBULLET_MISSING = ("pybullet is not installed on this platform (it has wheels for Linux x86-64 "
                    "only): use sim='twin', or pip install \"explore_kit[pybullet]\" to build it "
                    "from source.")
"""Why a pybullet World cannot be built here, in one sentence."""


def has_pybullet() -> bool:
    """Whether pybullet could be imported in this process."""
    return p is not None


def require_pybullet():
    """The pybullet module, or an ImportError in one sentence (PYBULLET_MISSING)."""
    if p is None:
        raise ImportError(PYBULLET_MISSING)
    return p


FORWARD, LEFT, RIGHT = 0, 1, 2
ACTION_NAMES = ("forward", "left", "right")


@dataclass(frozen=True)
class RobotSpec:
    """Sizes read from the robot's URDF [m]."""

    wheel_radius_m: float
    wheel_separation_m: float
    body_length_m: float
    body_width_m: float


def robot_urdf_path(name: str) -> str:
    """Filesystem path of a robot URDF shipped in explore_kit/assets/."""
    path = resources.files("explore_kit") / "assets" / name
    if not path.is_file():
        raise FileNotFoundError(f"Robot model '{name}' is not in explore_kit/assets/.")
    return str(path)


def read_robot_spec(urdf_path: str) -> RobotSpec:
    """Wheel radius, wheel separation and body size from a URDF like assets/diffbot.urdf."""
    root = ET.parse(urdf_path).getroot()
    radius = float(root.find("link[@name='left_wheel']/collision/geometry/cylinder").get("radius"))
    left_y = float(root.find("joint[@name='left_wheel_joint']/origin").get("xyz").split()[1])
    right_y = float(root.find("joint[@name='right_wheel_joint']/origin").get("xyz").split()[1])
    box = root.find("link[@name='base_link']/collision/geometry/box").get("size").split()
    return RobotSpec(radius, left_y - right_y, float(box[0]), float(box[1]))


def wheel_velocities(action: int, wheel_speed_rad_s: float) -> tuple[float, float]:
    """(left, right) wheel speeds [rad/s] of an action (Sec. III-C)."""
    v = wheel_speed_rad_s
    if action == FORWARD:
        return v, v
    if action == LEFT:
        return 0.0, v
    if action == RIGHT:
        return v, 0.0
    raise ValueError(f"Action must be 0 (forward), 1 (left) or 2 (right), got {action!r}.")


def beam_angles_rad(config: EnvConfig) -> np.ndarray:
    """Beam directions relative to the heading [rad], from right (-fov/2) to left (+fov/2)."""
    if config.fov_rad >= 2 * math.pi - 1e-9:
        return np.linspace(-math.pi, math.pi, config.n_beams, endpoint=False)
    return np.linspace(-config.fov_rad / 2, config.fov_rad / 2, config.n_beams)


def beam_endpoints(pose, angles_rad, ranges_m):
    """World (x, y) [m] of the points `ranges_m` [m] along the beams `angles_rad` [rad].

    pose: (x [m], y [m], heading [rad]) of the sensor; angles relative to the heading, as
    `beam_angles_rad` gives them. angles and ranges broadcast (e.g. (n, 1) angles and (k,)
    distances give (n, k) points of every beam); pose (0, 0, 0) gives the robot frame.
    """
    x, y, heading = pose
    angles = heading + np.asarray(angles_rad)
    return x + ranges_m * np.cos(angles), y + ranges_m * np.sin(angles)


class World:
    """One pybullet physics world holding the walls of a map and one robot.

    Use `reset_robot(x, y, heading)`, then `step(action)`; `scan()` casts the LiDAR and
    `pose()` reads the robot's (x [m], y [m], heading [rad]).
    """

    def __init__(self, occ_map: OccupancyMap, config: EnvConfig, gui: bool = False):
        require_pybullet()
        self.map = occ_map
        self.config = config
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        cid = self.client
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        # One stepSimulation call advances one control period in `substeps` physics steps.
        p.setPhysicsEngineParameter(
            fixedTimeStep=config.control_period_s,
            numSubSteps=config.substeps,
            physicsClientId=cid,
        )
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=cid)
        self.ground_id = p.createMultiBody(0, plane, physicsClientId=cid)
        self.wall_id = build_walls(occ_map, config.wall_height_m, cid)
        urdf = robot_urdf_path(config.robot_urdf)
        self.robot = read_robot_spec(urdf)
        self.robot_id = p.loadURDF(urdf, [0, 0, 0], physicsClientId=cid)
        joints = {
            p.getJointInfo(self.robot_id, j, physicsClientId=cid)[1].decode(): j
            for j in range(p.getNumJoints(self.robot_id, physicsClientId=cid))
        }
        self.wheel_joints = [joints["left_wheel_joint"], joints["right_wheel_joint"]]
        caster = joints["caster_joint"]
        p.changeDynamics(self.robot_id, caster, lateralFriction=0.0, rollingFriction=0.0,
                         spinningFriction=0.0, physicsClientId=cid)
        for wheel in self.wheel_joints:
            p.changeDynamics(self.robot_id, wheel, lateralFriction=1.0, physicsClientId=cid)
        self.beam_angles = beam_angles_rad(config)
        self._ray_from = np.empty((config.n_beams, 3))
        self._ray_to = np.empty((config.n_beams, 3))
        self._ray_from[:, 2] = self._ray_to[:, 2] = config.lidar_height_m

    # --- robot ------------------------------------------------------------------------------

    def reset_robot(self, x: float, y: float, heading: float) -> None:
        """Put the robot at rest at (x [m], y [m]) facing `heading` [rad]."""
        cid = self.client
        # Lift the robot clear of everything and let the broadphase drop its contact pairs:
        # otherwise Bullet's solver warm-starts from the last episode's contacts, and the same
        # seed would not give the same trajectory after a different history.
        p.resetBasePositionAndOrientation(self.robot_id, [0, 0, 100.0], [0, 0, 0, 1],
                                          physicsClientId=cid)
        p.performCollisionDetection(physicsClientId=cid)
        quat = p.getQuaternionFromEuler([0, 0, heading])
        p.resetBasePositionAndOrientation(self.robot_id, [x, y, 0.0], quat, physicsClientId=cid)
        p.resetBaseVelocity(self.robot_id, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
        for wheel in self.wheel_joints:
            p.resetJointState(self.robot_id, wheel, 0.0, 0.0, physicsClientId=cid)

    def step(self, action: int) -> None:
        """Hold the action's wheel velocities for one control period (config.substeps steps)."""
        left, right = wheel_velocities(action, self.config.wheel_speed_rad_s)
        p.setJointMotorControlArray(
            self.robot_id, self.wheel_joints, p.VELOCITY_CONTROL,
            targetVelocities=(left, right), forces=(20.0, 20.0), physicsClientId=self.client,
        )
        p.stepSimulation(physicsClientId=self.client)

    def pose(self) -> tuple[float, float, float]:
        """The robot's (x [m], y [m], heading [rad])."""
        (x, y, _), (qx, qy, qz, qw) = p.getBasePositionAndOrientation(
            self.robot_id, physicsClientId=self.client
        )
        heading = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        return x, y, heading

    def in_collision(self) -> bool:
        """True if any part of the robot touches a wall (real contact points, not distances)."""
        return bool(p.getContactPoints(self.robot_id, self.wall_id, physicsClientId=self.client))

    # --- LiDAR ------------------------------------------------------------------------------

    def scan(self, pose: tuple[float, float, float] | None = None) -> np.ndarray:
        """Cast the LiDAR from the robot: float32 (n_beams,) ranges / max range, in [0, 1].

        The sensor sits `lidar_height_m` above the floor, above the robot's body, so no beam
        can hit the robot itself; a beam that hits nothing reads 1.0.
        """
        pose = self.pose() if pose is None else pose
        self._ray_from[:, 0], self._ray_from[:, 1] = pose[0], pose[1]
        self._ray_to[:, 0], self._ray_to[:, 1] = beam_endpoints(pose, self.beam_angles,
                                                                self.config.max_range_m)
        hits = p.rayTestBatch(self._ray_from, self._ray_to, numThreads=1,
                              physicsClientId=self.client)
        return np.array([hit[2] for hit in hits], dtype=np.float32)

    def close(self) -> None:
        """Disconnect the physics server (safe to call twice)."""
        if self.client is not None and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = None


def build_walls(occ_map: OccupancyMap, height_m: float, client: int) -> int:
    """One static body: a triangle mesh of the sides and tops of the merged wall rectangles.

    A one-cell wall frame is added around the grid, so the robot can never leave the map.
    A static triangle mesh is ray-cast through Bullet's triangle BVH, about twice as fast as
    the same walls built from boxes, and collides with the robot just the same.
    """
    res = occ_map.resolution_m
    framed = np.pad(occ_map.occupied, 1, constant_values=True)
    rows = framed.shape[0]
    ox, oy = occ_map.origin_m[0] - res, occ_map.origin_m[1] - res
    vertices, indices = [], []
    # Corners 0-3 at the floor, 4-7 on top; four side faces and the top, two triangles each.
    faces = ((0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7), (4, 5, 6, 7))
    for r, c, n_rows, n_cols in merge_into_rectangles(framed):
        x0, x1 = ox + c * res, ox + (c + n_cols) * res
        y0, y1 = oy + (rows - r - n_rows) * res, oy + (rows - r) * res
        first = len(vertices)
        for z in (0.0, height_m):
            vertices += [[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]]
        for a, b, c_, d in faces:
            indices += [first + a, first + b, first + c_, first + a, first + c_, first + d]
    shape = p.createCollisionShape(p.GEOM_MESH, vertices=vertices, indices=indices,
                                   physicsClientId=client)
    return p.createMultiBody(0, shape, physicsClientId=client)
