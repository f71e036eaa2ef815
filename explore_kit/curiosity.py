"""Curiosity (Sec. III-E, Fig. 4, Eq. 9): the forward model of an Intrinsic Curiosity Module.

A forward model f(S_t, A_t; theta) predicts the next LiDAR scan S'_t+1. Where it predicts badly
the robot has seen little like this before, so its error is paid as an intrinsic reward, and
the model keeps learning from the replay memory, so the reward of a familiar transition fades.

- `ForwardModel`: 201-64-64-200, ReLU hidden layers, linear output (Sec. III-F).
- `prediction_error`: Eq. 9, as Pathak et al. compute it ("mse") or as printed ("signed").
- `Curiosity`: the model, its Adam optimiser, `intrinsic_reward` and `update`.

The network and its Adam are the ones of `explore_kit.agent` (one flat weight tensor and a
hand-written backward pass; see that module for why, and for the two torch settings the
caller should make before training).
"""

from __future__ import annotations

from typing import Sequence

import torch

from .agent import Adam, FlatMLP, read_checkpoint
from .config import CuriosityConfig

ERRORS = ("mse", "signed")


def action_feature(action, n_actions: int = 3) -> torch.Tensor:
    """The action as the forward model's one extra input: its index scaled to [0, 1].

    Sec. III-F gives the model 201 inputs, 200 ranges and 1 for the action, so the action is
    one number. Scaling the index (0 forward, 1 left, 2 right -> 0, 0.5, 1) puts it in the range
    of the scan, which lies in [0, 1]. Returns float32, shape (1,) for one action or (B, 1)
    for a batch of action indices.
    """
    action = torch.as_tensor(action)
    return (action.to(torch.float32) / (n_actions - 1)).reshape(*action.shape, 1)


def prediction_error(pred: torch.Tensor, target: torch.Tensor, error: str = "mse") -> torch.Tensor:
    """Eq. 9: the mean over the n scan dimensions of the error between S'_t+1 and S_t+1.

    error "mse": mean of (S'_t+1 - S_t+1)^2, the squared error of Pathak et al. (2017), [8].
    error "signed": sum of (S'_t+1 - S_t+1) / n, Eq. 9 as printed.
    The squared error is the default because signed differences cancel: a prediction too long
    on half of the beams and too short on the other half scores 0, however wrong it is, and
    the signed reward is negative whenever the model underestimates ranges, punishing novelty.
    pred, target: (..., n) ranges in [0, 1]; returns (...): squared range units for "mse",
    range units for "signed".
    """
    difference = pred - target
    if error == "mse":
        return difference.square().mean(dim=-1)
    if error == "signed":
        return difference.mean(dim=-1)
    raise ValueError(f"Unknown prediction error {error!r}: use 'mse' or 'signed'.")


class ForwardModel(FlatMLP):
    """f(S_t, A_t; theta) = S'_t+1 (Sec. III-E, Fig. 4; sizes from Sec. III-F).

    Input: the scan (obs_dim ranges in [0, 1]) followed by `action_feature(A_t)`, 201 numbers.
    Hidden layers of 64 and 64 ReLU units, a linear output of obs_dim predicted ranges.
    `model(obs, action)` runs with autograd; the inherited `predict` and `activations` take the
    201 inputs already joined (`inputs(obs, action)`) and build no graph.
    """

    def __init__(self, obs_dim: int = 200, hidden_sizes: Sequence[int] = (64, 64),
                 n_actions: int = 3, generator: torch.Generator | None = None):
        if n_actions < 2:
            raise ValueError(f"The forward model needs at least 2 actions, got {n_actions}.")
        super().__init__((obs_dim + 1, *hidden_sizes, obs_dim), generator)
        self.obs_dim, self.n_actions = int(obs_dim), int(n_actions)

    def inputs(self, obs, action) -> torch.Tensor:
        """concat(S_t, action_feature(A_t)): (obs_dim + 1,) or (B, obs_dim + 1)."""
        obs = torch.as_tensor(obs, dtype=torch.float32)
        return torch.cat((obs, action_feature(action, self.n_actions)), dim=-1)

    def forward(self, obs, action) -> torch.Tensor:
        """S'_t+1 predicted from S_t and A_t: (obs_dim,) or (B, obs_dim) ranges."""
        return super().forward(self.inputs(obs, action))


class Curiosity:
    """The intrinsic reward of Eq. 9 and the training of its forward model (Sec. IV-A).

    config: CuriosityConfig (hidden sizes, Adam learning rate 0.002, error "mse"/"signed").
    The caller adds config.scale * intrinsic_reward(...) to the extrinsic reward.
    seed: seeds the torch.Generator of the initial weights; the global RNG is not touched.
    """

    def __init__(self, config: CuriosityConfig, obs_dim: int = 200, seed: int = 0,
                 n_actions: int = 3):
        if config.error not in ERRORS:
            raise ValueError(f"Unknown CuriosityConfig.error {config.error!r}: use 'mse' or "
                             f"'signed'.")
        self.config = config
        generator = torch.Generator().manual_seed(seed)
        self.model = ForwardModel(obs_dim, config.hidden_sizes, n_actions, generator)
        self.optimizer = Adam(self.model.flat_params, self.model.flat_grads, config.learning_rate)
        # The model input of one transition, rewritten every env step (cheaper than a new one).
        self._one_input = torch.zeros(obs_dim + 1)

    def intrinsic_reward(self, obs, action: int, next_obs) -> float:
        """R_intrinsic of one transition (Eq. 9 with config.error), before scaling.

        obs, next_obs: scans of obs_dim ranges in [0, 1]; action: index. No learning happens.
        """
        model_input = self._one_input
        model_input[:-1] = torch.as_tensor(obs)
        model_input[-1] = action / (self.model.n_actions - 1)  # action_feature(A_t)
        pred = self.model.predict(model_input)
        return float(prediction_error(pred, torch.as_tensor(next_obs, dtype=torch.float32),
                                      self.config.error))

    def update(self, batch) -> float:
        """One Adam step on the mean squared error of the predicted next scans; returns it.

        batch: a replay `Batch` (obs, action, next_obs are used), B transitions. The model is
        always trained on the squared error, whatever config.error the reward uses.
        """
        activations = self.model.activations(self.model.inputs(batch.obs, batch.action))
        difference = activations[-1] - batch.next_obs
        loss = difference.square().mean()
        # d/dpred of mean((pred - next)^2) over all B * obs_dim numbers.
        self.model.backward(activations, difference.mul_(2.0 / difference.numel()))
        self.optimizer.step()
        return float(loss)

    def state_dict(self) -> dict:
        """{"model": ForwardModel state_dict, "optimizer": Adam state} (copies)."""
        model = {key: value.detach().clone() for key, value in self.model.state_dict().items()}
        return {"model": model, "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        """Restore `state_dict()`; ValueError naming `source` if it does not fit this model."""
        expected = {key: tuple(value.shape) for key, value in self.model.state_dict().items()}
        model = state.get("model") if isinstance(state, dict) else None
        found = ({key: tuple(getattr(value, "shape", ())) for key, value in model.items()}
                 if isinstance(model, dict) else None)
        if found != expected:
            raise ValueError(f"{source} holds no forward model of layer sizes "
                             f"{self.model.sizes}: expected a 'model' state_dict as written by "
                             f"Curiosity.state_dict().")
        self.model.load_state_dict(model)
        self.optimizer.load_state_dict(state.get("optimizer"), f"{source} ['optimizer']")

    def save(self, path) -> None:
        """Write `state_dict()` to `path` with torch.save."""
        torch.save(self.state_dict(), path)

    def load(self, path) -> None:
        """Restore a file written by `save`; FileNotFoundError or ValueError naming the file."""
        self.load_state_dict(read_checkpoint(path), f"Checkpoint {path}")
