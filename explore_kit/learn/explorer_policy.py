"""A trained explorer as a Policy (`explore_kit.world.episodes.Policy`), tested like any other.

Each step it adds the scan to its own map (`map_view.ExplorerView`, from the scan and the
odometry pose only), builds the observation and takes the most probable action:
argmax_a pi(a | o). Greedy, so an episode is the same every time from the same start.
"""

from __future__ import annotations

import numpy as np
import torch

from explore_kit.config import EnvConfig
from explore_kit.learn.explorer_net import ExplorerNet, read_explorer
from explore_kit.world.episodes import Policy
from explore_kit.world.map_view import ExplorerView, ViewSpec


class ExplorerPolicy(Policy):
    """A learned explorer acting greedily on its own map, scan and last actions."""

    def __init__(self, net: ExplorerNet, spec: ViewSpec, config: EnvConfig | None = None,
                 name: str = "explorer"):
        self.config = config if config is not None else EnvConfig()
        self.net, self.name = net.eval(), name
        self.view = ExplorerView(self.config, spec)
        if net.n_inputs != spec.size:
            raise ValueError(f"An explorer net of {net.n_inputs} inputs does not fit a view of "
                             f"{spec.size} values.")
        self.last_action = None

    def reset(self, seed: int) -> None:
        self.view.reset()
        self.last_action = None

    @torch.inference_mode()
    def act(self, obs, pose) -> int:
        o = self.view.observe(np.asarray(obs, dtype=np.float32), pose, self.last_action)
        logits, _ = self.net(torch.from_numpy(o)[None])
        self.last_action = int(logits[0].argmax())
        return self.last_action


def load_explorer_policy(path, config: EnvConfig | None = None, name: str = "explorer") -> ExplorerPolicy:
    """The explorer saved in `path` as a Policy for this env (`read_explorer`'s errors)."""
    config = config if config is not None else EnvConfig()
    net, spec, _ = read_explorer(path, n_beams=config.n_beams)
    return ExplorerPolicy(net, spec, config, name)
