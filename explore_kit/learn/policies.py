"""A Q-network as a Policy (`explore_kit.world.episodes.Policy`): it acts greedily, and is
tested like every other explorer.

- `QPolicy`: a one-scan Q-network (the paper's): argmax_a Q(s, a).
- `StackedQPolicy`: a k-scan Q-network (`TrainConfig.memory`), stacking the scans of the test
  episode itself, oldest first, k x n_beams ranges.
- `q_policy`, `load_q_policy`: the right one of the two for a net, or for a saved file (k
  read from the net's input size).
- `load_any_policy`: a saved file of either kind, a Q-network or a learned explorer
  (`explorer_policy.ExplorerPolicy`), as a Policy.
"""

from __future__ import annotations

import numpy as np
import torch

from explore_kit.learn.checkpoints import load_policy
from explore_kit.world.episodes import Policy


class QPolicy(Policy):
    """A Q-network acting greedily: argmax_a Q(s, a); the pose is not used."""

    def __init__(self, net: torch.nn.Module, name: str = "q-network"):
        self.net, self.name = net, name

    @torch.inference_mode()
    def act(self, obs, pose) -> int:
        return int(self.net(torch.as_tensor(obs, dtype=torch.float32)).argmax())


class StackedQPolicy(Policy):
    """A Q-network of n_inputs = k x n_beams acting greedily on the last k scans it was given."""

    def __init__(self, net: torch.nn.Module, n_beams: int, name: str = "q-network"):
        if net.n_inputs % n_beams:
            raise ValueError(f"A Q-network of {net.n_inputs} inputs does not see whole "
                             f"{n_beams}-beam scans.")
        self.net, self.n_beams, self.name = net, int(n_beams), name
        self.memory = net.n_inputs // n_beams
        self._stack = None

    def reset(self, seed: int) -> None:
        self._stack = None

    @torch.inference_mode()
    def act(self, obs, pose) -> int:
        obs = np.asarray(obs, dtype=np.float32)
        if self._stack is None:
            self._stack = np.tile(obs, self.memory)
        else:
            self._stack[:-self.n_beams] = self._stack[self.n_beams:]
            self._stack[-self.n_beams:] = obs
        return int(self.net(torch.from_numpy(self._stack)).argmax())


def q_policy(net: torch.nn.Module, n_beams: int, name: str = "q-network") -> Policy:
    """`QPolicy(net)` for a one-scan net (the paper's), a `StackedQPolicy` for a k-scan one."""
    if net.n_inputs == n_beams:
        return QPolicy(net, name=name)
    return StackedQPolicy(net, n_beams, name=name)


def load_q_policy(path, n_beams: int = 200, name: str = "q-network") -> Policy:
    """The Q-network saved in `path` as a Policy, for a run of any memory length.

    FileNotFoundError or ValueError in one sentence (`agent.load_policy`'s) if the file is
    missing or holds no Q-network whose inputs are a whole number of n_beams-range scans.
    """
    net = load_policy(path, n_inputs=None)
    if net.n_inputs % n_beams:
        load_policy(path, n_inputs=n_beams)  # raises load_policy's sentence about the inputs
    return q_policy(net, n_beams, name)


def load_any_policy(path, config=None, name: str = "policy") -> Policy:
    """The policy saved in `path`, a Q-network (`load_q_policy`) or a learned explorer
    (`explorer_policy.load_explorer_policy`), for an env of `config` (EnvConfig; default
    EnvConfig()). Their errors, in one sentence, for a file that is neither or does not fit."""
    from explore_kit.config import EnvConfig
    from explore_kit.learn.explorer_net import is_explorer_file
    from explore_kit.learn.explorer_policy import load_explorer_policy

    config = config if config is not None else EnvConfig()
    if is_explorer_file(path):
        return load_explorer_policy(path, config, name)
    return load_q_policy(path, n_beams=config.n_beams, name=name)
