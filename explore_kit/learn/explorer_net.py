"""The learned explorer's network and its file: an actor-critic MLP on `map_view`'s observation.

    h = ReLU(W2 ReLU(W1 o + b1) + b2)          o: ExplorerView's observation (ViewSpec.size,)
    logits = Wp h + bp   (3 actions)           pi(a | o) = softmax(logits)_a
    V(o) = Wv h + bv     (explored m² still to come, discounted)

One trunk feeds both heads, so acting and learning cost one pass. The file (`save_explorer`)
holds the weights, the hidden sizes, the ViewSpec and the env's beam count, under
kind = "explorer", so that a Q-network file and an explorer file are never mistaken for each
other (`read_explorer` refuses anything else in one sentence).
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from explore_kit.learn.checkpoints import read_checkpoint
from explore_kit.world.map_view import N_ACTIONS, ViewSpec

KIND = "explorer"
FORMAT_VERSION = 1


class ExplorerNet(nn.Module):
    """Actor-critic MLP: observation -> hidden layers (ReLU) -> (action logits, value)."""

    def __init__(self, n_inputs: int, hidden: tuple[int, ...] = (128, 128),
                 generator: torch.Generator | None = None):
        super().__init__()
        self.n_inputs, self.hidden = int(n_inputs), tuple(int(h) for h in hidden)
        layers, width = [], self.n_inputs
        for h in self.hidden:
            layers += [nn.Linear(width, h), nn.ReLU()]
            width = h
        self.trunk = nn.Sequential(*layers)
        self.policy = nn.Linear(width, N_ACTIONS)
        self.value = nn.Linear(width, 1)
        self._init(generator)

    def _init(self, generator: torch.Generator | None) -> None:
        # Orthogonal weights (gain sqrt 2 in the trunk, 0.01 for the policy head: a near-uniform
        # first policy, 1 for the value), zero biases: the usual PPO start.
        with torch.no_grad():
            for layer, gain in [(m, 2**0.5) for m in self.trunk if isinstance(m, nn.Linear)] + [
                    (self.policy, 0.01), (self.value, 1.0)]:
                flat = torch.randn(layer.weight.shape, generator=generator)
                q, r = torch.linalg.qr(flat if flat.shape[0] >= flat.shape[1] else flat.T)
                q = q * torch.sign(torch.diagonal(r))
                layer.weight.copy_(gain * (q if flat.shape[0] >= flat.shape[1] else q.T))
                layer.bias.zero_()

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits (n, 3), value (n,)) for observations (n, n_inputs)."""
        h = self.trunk(obs)
        return self.policy(h), self.value(h).squeeze(-1)


def save_explorer(path, net: ExplorerNet, spec: ViewSpec, n_beams: int, extra: dict | None = None) -> Path:
    """Write the explorer's file (weights, sizes, view, beams, and `extra` facts) atomically."""
    path = Path(path)
    payload = {"kind": KIND, "format": FORMAT_VERSION, "hidden": list(net.hidden),
               "n_inputs": net.n_inputs, "view": spec.to_dict(), "n_beams": int(n_beams),
               "state_dict": net.state_dict(), **(extra or {})}
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)
    return path


def is_explorer_file(path) -> bool:
    """Does `path` hold an explorer (not a Q-network)? False for unreadable files too."""
    try:
        state = read_checkpoint(path)
    except (ValueError, FileNotFoundError):
        return False
    return isinstance(state, dict) and state.get("kind") == KIND


def read_explorer(path, n_beams: int | None = None) -> tuple[ExplorerNet, ViewSpec, dict]:
    """(net in eval mode, its ViewSpec, the whole payload) of an explorer file.

    ValueError in one sentence naming the file if it is not an explorer's, its view does not
    fit a scan of `n_beams` ranges, or its weights are not finite."""
    state = read_checkpoint(path)
    if not (isinstance(state, dict) and state.get("kind") == KIND):
        raise ValueError(f"File {path} holds no learned explorer (it has no kind='{KIND}'); a "
                         f"Q-network of the paper is tested with 'explore-kit evaluate'.")
    spec = ViewSpec.from_dict(state["view"])
    if n_beams is not None and int(state["n_beams"]) != int(n_beams):
        raise ValueError(f"Explorer {path} was trained on {state['n_beams']}-beam scans; this env "
                         f"gives {n_beams} beams, so its observation does not fit.")
    if int(state["n_inputs"]) != spec.size:
        raise ValueError(f"Explorer {path} has {state['n_inputs']} inputs but its view makes "
                         f"{spec.size}: the file is inconsistent.")
    for key, tensor in state["state_dict"].items():
        if not torch.isfinite(tensor).all():
            raise ValueError(f"Explorer {path} holds NaN or infinite weights in {key}.")
    net = ExplorerNet(spec.size, tuple(state["hidden"]), torch.Generator())
    net.load_state_dict(state["state_dict"])
    return net.eval(), spec, state
