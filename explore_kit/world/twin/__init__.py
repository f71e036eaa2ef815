"""The twin: a second implementation of the world, in numba, for many robots at once.

`TwinWorld` (world.py) steps K robots in one compiled call (kernel.py): the motion of
pybullet's robot as identified from its trajectories (motion.py, identify.py), the 200-beam
LiDAR as GridLidar's exact grid march, the footprint against the walls, the explored cells
as CoverageGrid marks them. `measure_twin_speed` (speed.py) times it against the pybullet env.
"""

from explore_kit.world.twin.speed import measure_twin_speed
from explore_kit.world.twin.world import TwinWorld, check_representable

__all__ = ["TwinWorld", "check_representable", "measure_twin_speed"]
