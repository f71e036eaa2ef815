"""explore_kit: learned robot exploration with Double DQN and curiosity, rebuilt to teach.

The paper: "Exploration of Unknown Environment using Deep Reinforcement Learning". A
differential-drive robot with a 200-beam LiDAR learns to explore a map it has never seen.
"""

import gymnasium as _gym

from explore_kit.config import AgentConfig, CuriosityConfig, EnvConfig, TrainConfig, paper, quick
from explore_kit.world.env import ExploreEnv
from explore_kit.world.maps import OccupancyMap, builtin_map_names, load_map

__version__ = "0.1.0"

__all__ = [
    "AgentConfig", "CuriosityConfig", "EnvConfig", "TrainConfig", "paper", "quick",
    "ExploreEnv", "OccupancyMap", "builtin_map_names", "load_map", "__version__",
]

if "ExploreKit-v0" not in _gym.registry:
    _gym.register(id="ExploreKit-v0", entry_point="explore_kit.world.env:ExploreEnv",
                  vector_entry_point="explore_kit.world.vector_env:make_vector_env")
