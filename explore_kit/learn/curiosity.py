"""Curiosity (Sec. III-E, Fig. 4, Eq. 9): the forward model of an Intrinsic Curiosity Module.

A forward model f(S_t, A_t; theta) predicts the next LiDAR scan S'_t+1. Where it predicts badly
the robot has seen little like this before, so its error is paid as an intrinsic reward, and
the model keeps learning from the replay memory, so the reward of a familiar transition fades.

- `ForwardModel`: 201-64-64-200, ReLU hidden layers, linear output (Sec. III-F).
- `prediction_error`: Eq. 9, as Pathak et al. compute it ("mse") or as printed ("signed").
- `Curiosity`: the model, its Adam optimiser, `intrinsic_reward` and `update`.

Two backends, as for the Q-network (see `explore_kit.learn.agent`): "torch", the code to read
(`nn.Sequential`, `loss.backward()`, `torch.optim.Adam`), and "fast", the default, the same
step on the flat weights and hand-written backward pass of `explore_kit.learn.fast.flat_nets`.
"""

from __future__ import annotations

from typing import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from explore_kit.learn.fast import flat_nets as fastnets
from explore_kit.learn.checkpoints import SavesStateDict
from explore_kit.learn.icm import ICM
from explore_kit.learn.nets import adam, mlp
from explore_kit.learn.rnd import RND
from explore_kit.config import CuriosityConfig, check_choice

ERRORS = ("mse", "signed")
MODULES = ("forward", "rnd", "icm")
"""CuriosityConfig.module: this forward model, `explore_kit.learn.rnd.RND`, `explore_kit.learn.icm.ICM`."""


def action_feature(action, n_actions: int = 3) -> torch.Tensor:
    """The action as the forward model's one extra input: its index scaled to [0, 1].

    Sec. III-F gives the model 201 inputs, 200 ranges and 1 for the action, so the action is
    one number. Scaling the index (0 forward, 1 left, 2 right -> 0, 0.5, 1) puts it in the range
    of the scan, which lies in [0, 1]. Returns float32, shape (1,) for one action or (B, 1)
    for a batch of action indices.
    """
    action = torch.as_tensor(action)
    return (action.to(torch.float32) / (n_actions - 1)).reshape(*action.shape, 1)


def forward_model_input(obs, action, n_actions: int = 3, out: torch.Tensor | None = None
                        ) -> torch.Tensor:
    """concat(S_t, action_feature(A_t)): the forward model's obs_dim + 1 inputs.

    obs: scans (..., obs_dim), ranges in [0, 1]; action: indices (...,), the same leading
    shape: one transition, a batch (B,) or K runs' batches (K, B). Returns float32
    (..., obs_dim + 1), written into `out` if given (a buffer reused every step).
    """
    obs = torch.as_tensor(obs, dtype=torch.float32)
    feature = action_feature(action, n_actions)
    if out is None:
        return torch.cat((obs, feature), dim=-1)
    out[..., :-1] = obs
    out[..., -1:] = feature
    return out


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


class ForwardModel(nn.Module):
    """f(S_t, A_t; theta) = S'_t+1 (Sec. III-E, Fig. 4; sizes from Sec. III-F).

    Input: the scan (obs_dim ranges in [0, 1]) followed by `action_feature(A_t)`, 201 numbers.
    Hidden layers of 64 and 64 ReLU units, a linear output of obs_dim predicted ranges.
    `model(obs, action)` runs with autograd; `predict` takes the 201 inputs already joined
    (`inputs(obs, action)`) and builds no graph.
    backend: "torch" (`layers` is an nets.MLP) or "fast" (a fastnets.FlatMLP); the same
    state_dict either way.
    """

    def __init__(self, obs_dim: int = 200, hidden_sizes: Sequence[int] = (64, 64),
                 n_actions: int = 3, generator: torch.Generator | None = None,
                 backend: str = "torch"):
        if n_actions < 2:
            raise ValueError(f"The forward model needs at least 2 actions, got {n_actions}.")
        super().__init__()
        self.layers = mlp((obs_dim + 1, *hidden_sizes, obs_dim), generator, backend)
        self.sizes, self.backend = self.layers.sizes, backend
        self.obs_dim, self.n_actions = int(obs_dim), int(n_actions)

    def inputs(self, obs, action, out: torch.Tensor | None = None) -> torch.Tensor:
        """`forward_model_input`: (obs_dim + 1,) or (B, obs_dim + 1), into `out` if given."""
        return forward_model_input(obs, action, self.n_actions, out)

    def forward(self, obs, action) -> torch.Tensor:
        """S'_t+1 predicted from S_t and A_t: (obs_dim,) or (B, obs_dim) ranges."""
        return self.layers(self.inputs(obs, action))

    def predict(self, inputs: torch.Tensor) -> torch.Tensor:
        """S'_t+1 from `inputs(obs, action)`, without an autograd graph."""
        return self.layers.predict(inputs)


class Curiosity(SavesStateDict):
    """The intrinsic reward of Eq. 9 and the training of its forward model (Sec. IV-A).

    config: CuriosityConfig (hidden sizes, Adam learning rate 0.002, error "mse"/"signed").
    The caller adds config.scale * intrinsic_reward(...) to the extrinsic reward.
    seed: seeds the torch.Generator of the initial weights (the same weights for both
    backends); the global RNG is not touched.
    backend: "torch" or "fast", as AgentConfig.backend (train passes that one).
    """

    def __init__(self, config: CuriosityConfig, obs_dim: int = 200, seed: int = 0,
                 n_actions: int = 3, backend: str = "fast"):
        check_choice(config.error, ERRORS, "CuriosityConfig.error")
        self.config, self.backend = config, fastnets.check_backend(backend)
        generator = torch.Generator().manual_seed(seed)
        self.model = ForwardModel(obs_dim, config.hidden_sizes, n_actions, generator, backend)
        self.optimizer = adam(self.model, config.learning_rate, backend)
        # The model input of one transition, rewritten every env step (cheaper than a new one).
        self._one_input = torch.zeros(obs_dim + 1)

    def intrinsic_reward(self, obs, action: int, next_obs) -> float:
        """R_intrinsic of one transition (Eq. 9 with config.error), before scaling.

        obs, next_obs: scans of obs_dim ranges in [0, 1]; action: index. No learning happens.
        """
        pred = self.model.predict(self.model.inputs(obs, action, out=self._one_input))
        return float(prediction_error(pred, torch.as_tensor(next_obs, dtype=torch.float32),
                                      self.config.error))

    def intrinsic_rewards(self, obs, action, next_obs) -> torch.Tensor:
        """`intrinsic_reward` of a batch at once, (B,), without learning: the rewards of
        sampled transitions recomputed by the model as it is now (CuriosityConfig.relabel).
        obs, next_obs: (B, obs_dim) scans; action: (B,) indices."""
        pred = self.model.predict(self.model.inputs(obs, action))
        return prediction_error(pred, torch.as_tensor(next_obs, dtype=torch.float32),
                                self.config.error)

    def update(self, batch) -> float:
        """One Adam step on the mean squared error of the predicted next scans; returns it.

        batch: a replay `Batch` (obs, action, next_obs are used), B transitions. The model is
        always trained on the squared error, whatever config.error the reward uses.
        """
        if self.backend == "fast":
            return self._fast_update(batch)
        loss = F.mse_loss(self.model(batch.obs, batch.action), batch.next_obs)
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        return loss.item()

    def _fast_update(self, batch) -> float:
        """`update` on the fast backend: the same loss, its gradient by hand (fastnets)."""
        return float(fast_forward_model_update(self.model.layers, self.optimizer,
                                               self.model.inputs(batch.obs, batch.action),
                                               batch.next_obs))

    def state_dict(self) -> dict:
        """{"model": ForwardModel state_dict, "optimizer": Adam state} (copies), the same for
        both backends."""
        model = {key: value.detach().clone() for key, value in self.model.state_dict().items()}
        return {"model": model, "optimizer": fastnets.adam_state_dict(self.optimizer)}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        """Restore `state_dict()`; ValueError naming `source` if it does not fit this model."""
        other = state.get("module") if isinstance(state, dict) else None
        if other not in (None, "forward"):  # RND and ICM name their module; this one never did
            raise ValueError(f"{source} holds the state of the {other!r} curiosity module, not "
                             f"of the paper's forward model: train with the same "
                             f"CuriosityConfig.module as the run that wrote it.")
        expected = {key: tuple(value.shape) for key, value in self.model.state_dict().items()}
        model = state.get("model") if isinstance(state, dict) else None
        found = ({key: tuple(getattr(value, "shape", ())) for key, value in model.items()}
                 if isinstance(model, dict) else None)
        if found != expected:
            raise ValueError(f"{source} holds no forward model of layer sizes "
                             f"{self.model.sizes}: expected a 'model' state_dict as written by "
                             f"Curiosity.state_dict().")
        fastnets.load_adam_state_dict(self.optimizer, state.get("optimizer"),
                                      f"{source} ['optimizer']")
        self.model.load_state_dict(model)


def fast_forward_model_update(layers, optimizer, inputs: torch.Tensor,
                              next_obs: torch.Tensor) -> torch.Tensor:
    """One fast-backend Adam step on the mean squared error of the predicted next scans;
    returns that loss [squared range units].

    layers: a `fastnets.FlatMLP` with its `fastnets.Adam` (one run: inputs (B, obs_dim + 1),
    next_obs (B, obs_dim), a 0-d loss), or a `fastnets.StackedMLP` with its
    `fastnets.StackedAdam` (K runs: (K, B, ...) stacks, each run's loss (K,)).
    """
    activations = layers.activations(inputs)
    difference = activations[-1] - next_obs
    stacked = difference.dim() == 3
    losses = difference.square().mean(dim=(1, 2)) if stacked else difference.square().mean()
    # d/dpred of mean((pred - next)^2) over the B * obs_dim numbers of each run.
    per_run = difference[0].numel() if stacked else difference.numel()
    layers.backward(activations, difference.mul_(2.0 / per_run))
    optimizer.step()
    return losses


def make_curiosity(config: CuriosityConfig, obs_dim: int = 200, seed: int = 0,
                   n_actions: int = 3, backend: str = "fast"):
    """The curiosity module CuriosityConfig.module names: `Curiosity` (the paper's forward
    model, on `backend`), `rnd.RND` or `icm.ICM` (plain autograd, whatever the backend).
    All three have intrinsic_reward, intrinsic_rewards, update, state_dict, load_state_dict."""
    module = check_choice(config.module, MODULES, "curiosity module")
    if module == "forward":
        return Curiosity(config, obs_dim=obs_dim, seed=seed, n_actions=n_actions, backend=backend)
    if module == "rnd":
        return RND(config, obs_dim=obs_dim, seed=seed, n_actions=n_actions)
    return ICM(config, obs_dim=obs_dim, seed=seed, n_actions=n_actions)
