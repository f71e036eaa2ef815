"""Comparing two paths of the robot, e.g. pybullet's and the twin's under the same actions."""

from __future__ import annotations

import math

import numpy as np


def pose_errors(poses_a, poses_b) -> tuple[np.ndarray, np.ndarray]:
    """(position error [m], heading error [rad], in [0, pi]) (n,) between two paths of poses
    (n, 3: x [m], y [m], heading [rad]), compared row by row over the shorter one."""
    a, b = np.asarray(poses_a, dtype=np.float64), np.asarray(poses_b, dtype=np.float64)
    n = min(len(a), len(b))
    a, b = a[:n], b[:n]
    heading = np.abs((a[:, 2] - b[:, 2] + math.pi) % (2 * math.pi) - math.pi)
    return np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]), heading
