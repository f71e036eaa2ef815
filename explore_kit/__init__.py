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
    "DDQNAgent", "Curiosity",
]

_LEARNING = {"DDQNAgent": "explore_kit.learn.agent", "Curiosity": "explore_kit.learn.curiosity"}
"""Names importable from the top whose modules load torch: imported on first use, so that
`import explore_kit` (and `explore-kit --help`) stays quick."""


def __getattr__(name: str):
    if name in _LEARNING:
        import importlib

        return getattr(importlib.import_module(_LEARNING[name]), name)
    raise AttributeError(f"module 'explore_kit' has no attribute {name!r}")

if "ExploreKit-v0" not in _gym.registry:
    _gym.register(id="ExploreKit-v0", entry_point="explore_kit.world.env:ExploreEnv",
                  vector_entry_point="explore_kit.world.vector_env:make_vector_env")
