"""The networks of the kit and their optimiser: fully connected nets with seeded weights.

- `MLP`: nn.Sequential(Linear, ReLU, Linear, ReLU, Linear), weights drawn from a seeded generator.
- `mlp`: an MLP, or the same net as a `fastnets.FlatMLP` (AgentConfig.backend "fast").
- `QNetwork`: Q(s, .; w), 200 LiDAR ranges in, 3 Q-values out (200-64-64-3, Sec. III-F).
- `adam`: the Adam optimiser of a net, for either backend.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Sequence

import torch
from torch import nn

from explore_kit.learn.fast import flat_nets as fastnets


class MLP(nn.Sequential):
    """A fully connected network: nn.Sequential(Linear, ReLU, ..., Linear), linear output.

    The Linear layers are named "0", "1", ... and the ReLUs "relu0", "relu1", ..., so the
    state_dict keys (0.weight, 0.bias, 1.weight, ...) count weight layers, as
    `fastnets.FlatMLP`'s do.

    sizes: layer widths from input to output, e.g. (200, 64, 64, 3).
    generator: torch.Generator for the initial weights (None: torch's global generator).
    """

    def __init__(self, sizes: Sequence[int], generator: torch.Generator | None = None):
        sizes = tuple(int(size) for size in sizes)
        if len(sizes) < 2 or min(sizes) < 1:
            raise ValueError(f"An MLP needs at least two positive layer sizes, got {sizes}.")
        layers = OrderedDict()
        for index, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:])):
            # skip_init: no draw from torch's global RNG; reset_parameters draws from `generator`.
            layers[str(index)] = nn.utils.skip_init(nn.Linear, n_in, n_out)
            if index < len(sizes) - 2:
                layers[f"relu{index}"] = nn.ReLU()
        super().__init__(layers)
        self.sizes = sizes
        self.reset_parameters(generator)

    @torch.no_grad()
    def reset_parameters(self, generator: torch.Generator | None = None) -> None:
        """torch's default nn.Linear init, drawn from `generator`: weights and biases uniform
        in [-1/sqrt(n_in), 1/sqrt(n_in)], layer by layer, weight before bias."""
        for layer in self:
            if isinstance(layer, nn.Linear):
                bound = 1.0 / math.sqrt(layer.in_features)
                layer.weight.uniform_(-bound, bound, generator=generator)
                layer.bias.uniform_(-bound, bound, generator=generator)

    @torch.no_grad()
    def predict(self, x: torch.Tensor) -> torch.Tensor:
        """The output for input x without an autograd graph (for targets and acting)."""
        return self(x)


def mlp(sizes: Sequence[int], generator: torch.Generator | None = None,
        backend: str = "torch") -> nn.Module:
    """An `MLP` ("torch") or the same network, same initial weights, as a `fastnets.FlatMLP`
    ("fast"). Both have `predict(x)` (the output without an autograd graph) and `sizes`."""
    layers = MLP(sizes, generator)
    if fastnets.check_backend(backend) == "fast":
        return fastnets.FlatMLP.copy_of(layers)
    return layers


class QNetwork(nn.Module):
    """Q(s, .; w): the LiDAR scan s in, one Q-value per action out (Sec. III-F).

    200 inputs (ranges in [0, 1]), hidden layers of 64 and 64 ReLU units, 3 linear outputs
    (0 forward, 1 left, 2 right). Q-values are in reward units (Eq. 8: -100 per collision).
    backend: "torch" (`layers` is an `MLP`) or "fast" (a `fastnets.FlatMLP`); the same
    state_dict either way.
    """

    def __init__(self, n_inputs: int = 200, n_actions: int = 3,
                 hidden_sizes: Sequence[int] = (64, 64), generator: torch.Generator | None = None,
                 backend: str = "torch"):
        super().__init__()
        self.layers = mlp((n_inputs, *hidden_sizes, n_actions), generator, backend)
        self.sizes, self.backend = self.layers.sizes, backend
        self.n_inputs, self.n_actions = int(n_inputs), int(n_actions)
        self.hidden_sizes = tuple(self.sizes[1:-1])

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Q(s, a; w) for every action a: (n_actions,) for one scan, (B, n_actions) for B."""
        return self.layers(obs)

    def predict(self, obs: torch.Tensor) -> torch.Tensor:
        """The same Q-values without an autograd graph."""
        return self.layers.predict(obs)


def adam(net: nn.Module, learning_rate: float, backend: str):
    """The optimiser of a net: torch.optim.Adam ("torch"), or fastnets.Adam on the flat
    weights of its `layers` ("fast"). The same maths (Kingma & Ba, 2015).

    fused=True computes Adam for all parameters in one kernel instead of several tensor ops per
    parameter: about 1.3x faster per update on these nets than the default (and than
    foreach=True, which is no faster here). torch before 2.4 has no fused Adam on the CPU.
    """
    if backend == "fast":
        return fastnets.Adam(net.layers.flat_params, net.layers.flat_grads, learning_rate)
    try:
        return torch.optim.Adam(net.parameters(), lr=learning_rate, fused=True)
    except RuntimeError:  # torch < 2.4: fused only on GPUs
        return torch.optim.Adam(net.parameters(), lr=learning_rate)


def as_float(x) -> torch.Tensor:
    """A float32 tensor of x (numpy arrays and float32 tensors are not copied)."""
    return torch.as_tensor(x, dtype=torch.float32)
