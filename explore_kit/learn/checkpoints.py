"""Saved weights: writing and reading checkpoints, and a saved Q-network back as a policy.

- `SavesStateDict`: `save(path)` and `load(path)` of the agent and every curiosity module.
- `read_checkpoint`: torch.load with errors that name the file.
- `q_network_sizes`: the layer sizes a QNetwork state_dict describes.
- `load_policy`: a saved Q-network back, ready for a greedy test run.
"""

from __future__ import annotations

import errno
from pathlib import Path

import torch

from explore_kit.learn.nets import QNetwork


class SavesStateDict:
    """`save(path)` and `load(path)` of anything with `state_dict` and `load_state_dict`
    (the agent and every curiosity module)."""

    def save(self, path) -> None:
        """Write `state_dict()` to `path` with torch.save (an agent's reads back with
        `load_policy` too). OSError naming `path` if it cannot be written: torch.save reports
        a full disk as a RuntimeError from its zip writer ("unexpected pos ..."), which says
        neither."""
        try:
            torch.save(self.state_dict(), path)
        except RuntimeError as error:
            raise OSError(errno.EIO, f"torch.save could not write the checkpoint (is the disk "
                                     f"full?)", str(path)) from error

    def load(self, path) -> None:
        """Restore a file written by `save`; FileNotFoundError or ValueError naming the file."""
        self.load_state_dict(read_checkpoint(path), f"Checkpoint {path}")


def read_checkpoint(path) -> dict:
    """torch.load(path, weights_only=True), with errors that name the file.

    FileNotFoundError if there is no such file; ValueError if torch cannot read it.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Checkpoint {path} does not exist.")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises many kinds here: pickle, zip, EOF, runtime errors
        # One sentence for the user; torch's own (multi-line) message stays in the chain.
        raise ValueError(f"Checkpoint {path} is corrupt or not a torch checkpoint "
                         f"({type(error).__name__}).") from error


def q_network_sizes(state, source: str = "the state dict") -> tuple[int, ...]:
    """The layer sizes (n_inputs, *hidden_sizes, n_actions) a QNetwork state_dict describes.

    ValueError naming `source` if the keys are not layers.0.weight, layers.0.bias, ... or
    the shapes do not chain.
    """
    if not isinstance(state, dict) or not state:
        raise ValueError(f"{source} is not a QNetwork state_dict.")
    n_layers = len(state) // 2
    expected_keys = {f"layers.{i}.{kind}" for i in range(n_layers) for kind in ("weight", "bias")}
    if set(state) != expected_keys:
        raise ValueError(f"{source} is not a QNetwork state_dict: expected keys layers.0.weight, "
                         f"layers.0.bias, ..., got {sorted(state)[:6]}.")
    sizes = []
    for i in range(n_layers):
        weight, bias = state[f"layers.{i}.weight"], state[f"layers.{i}.bias"]
        if (not isinstance(weight, torch.Tensor) or not isinstance(bias, torch.Tensor)
                or weight.dim() != 2 or tuple(bias.shape) != (weight.shape[0],)
                or (sizes and weight.shape[1] != sizes[-1])):
            raise ValueError(f"{source} has a layers.{i} weight or bias of the wrong shape "
                             f"(weight {tuple(getattr(weight, 'shape', ()))}, bias "
                             f"{tuple(getattr(bias, 'shape', ()))}, input size expected "
                             f"{sizes[-1] if sizes else 'any'}).")
        if not sizes:
            sizes.append(int(weight.shape[1]))
        sizes.append(int(weight.shape[0]))
    return tuple(sizes)


def load_policy(path, n_inputs: int | None = 200, n_actions: int | None = 3,
                backend: str = "fast") -> QNetwork:
    """The online Q-network of a file written by `DDQNAgent.save` with either backend (or a
    bare QNetwork state_dict), with the hidden layer sizes read from the file.

    n_inputs: the ranges per scan the env gives (EnvConfig().n_beams = 200); n_actions: the
    env's actions (3: forward, left, right); None skips that check. backend: of the returned
    QNetwork; "fast" (the default) acts with the numbers, and the speed, of training's nets.
    FileNotFoundError if the file is missing; ValueError in one sentence naming the file if it
    is corrupt, holds no Q-network, maps another number of inputs or actions, or holds NaN or
    infinite weights.
    """
    state = read_checkpoint(path)
    if isinstance(state, dict) and state.get("kind") == "explorer":
        raise ValueError(f"Checkpoint {path} holds a learned explorer, not a Q-network of the "
                         f"paper: test it with 'explore-kit compare --policies {path}'.")
    if isinstance(state, dict) and "online" in state:
        state = state["online"]
    sizes = q_network_sizes(state, f"Checkpoint {path}")
    if (n_inputs is not None and sizes[0] != n_inputs) or (
            n_actions is not None and sizes[-1] != n_actions):
        raise ValueError(f"Checkpoint {path} maps {sizes[0]} inputs to {sizes[-1]} actions; "
                         f"expected {n_inputs if n_inputs is not None else 'any number of'} "
                         f"inputs (one range per LiDAR beam, EnvConfig.n_beams) and "
                         f"{n_actions if n_actions is not None else 'any number of'} actions.")
    for key, tensor in state.items():
        bad = int((~torch.isfinite(tensor)).sum())
        if bad:
            raise ValueError(f"Checkpoint {path} holds {bad} NaN or infinite weights in {key} "
                             f"(of {tensor.numel()}), so its Q-values are not numbers.")
    # A throwaway generator: the initial weights are overwritten, and torch's global RNG stays put.
    net = QNetwork(sizes[0], sizes[-1], sizes[1:-1], torch.Generator(), backend)
    net.load_state_dict(state)
    return net.eval()
