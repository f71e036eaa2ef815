"""The whole Intrinsic Curiosity Module of Pathak, Agrawal, Efros and Darrell (2017), on the scan.

Read it next to `explore_kit.learn.curiosity`. The paper's Fig. 4 keeps only ICM's forward model and
predicts the next *scan*. Pathak et al. predict the next scan's *features* phi(S_t+1), and
learn those features with an inverse model that guesses the action from two consecutive
features. Features then only need to hold what the robot's action changes, so parts of the
scan it cannot influence stop paying curiosity.

    phi:      encoder,       S_t -> phi(S_t)               obs_dim-64-feature_size, ELU
    inverse:  g(phi(S_t), phi(S_t+1)) -> logits of A_t     2 feature_size-64-n_actions
    forward:  f(phi(S_t), one-hot A_t) -> phi^(S_t+1)      (feature_size + n_actions)-64-feature_size

    L_I = cross entropy of g's logits against A_t             (Eq. 3 of Pathak et al.)
    L_F = 1/2 || phi^(S_t+1) - phi(S_t+1) ||^2, summed over the features   (Eq. 5)
    loss = (1 - beta) L_I + beta L_F,  beta = 0.2             (Eq. 7, CuriosityConfig.icm_beta)
    r_int = 1/2 || phi^(S_t+1) - phi(S_t+1) ||^2              (Eq. 6; their eta is our scale)

Both losses train the encoder, as in the paper's joint objective. Loss weights, from Pathak et
al. (2017), Sec. 2.3: beta = 0.2 and lambda = 0.1. Their Eq. 7 is
min -lambda E_pi[sum r] + (1 - beta) L_I + beta L_F over the policy and the ICM together;
lambda weighs the *policy's* loss against the ICM's. Here the Q-network and the ICM share no
weights and each has its own Adam, whose step does not change when a loss is multiplied by a
constant (up to Adam's epsilon), so lambda has no effect in the kit: it is kept as `LAMBDA`,
for the record, and not applied. Layer widths (CuriosityConfig.hidden_sizes[0] and
.feature_size) are not Pathak's: theirs are four convolutions of 42 x 42 images to 288 features
and 256-unit heads.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from explore_kit.config import CuriosityConfig
from explore_kit.learn.rnd import StateOfParts

BETA = 0.2
"""Pathak et al. (2017): weight of the forward loss against the inverse loss (the default of
CuriosityConfig.icm_beta)."""
LAMBDA = 0.1
"""Pathak et al. (2017): weight of the policy's loss against the ICM's; no effect here (module
docstring)."""


class ICM(StateOfParts):
    """ICM's reward and the joint training of encoder, inverse and forward model, with
    `Curiosity`'s interface. seed: the initial weights (the global RNG is left as it was)."""

    NAME, module = "ICM", "icm"

    def __init__(self, config: CuriosityConfig, obs_dim: int = 200, seed: int = 0, n_actions: int = 3):
        self.config, self.n_actions, self.beta = config, int(n_actions), float(config.icm_beta)
        hidden, features = config.hidden_sizes[0], config.feature_size
        with torch.random.fork_rng(devices=[]):  # seeded weights, global RNG untouched
            torch.manual_seed(seed)
            self.encoder = nn.Sequential(nn.Linear(obs_dim, hidden), nn.ELU(),
                                         nn.Linear(hidden, features), nn.ELU())
            self.inverse = nn.Sequential(nn.Linear(2 * features, hidden), nn.ReLU(),
                                         nn.Linear(hidden, n_actions))
            self.forward = nn.Sequential(nn.Linear(features + n_actions, hidden), nn.ReLU(),
                                         nn.Linear(hidden, features))
        self.nets = nn.ModuleDict({"encoder": self.encoder, "inverse": self.inverse,
                                   "forward_model": self.forward})
        self.optimizer = torch.optim.Adam(self.nets.parameters(), lr=config.learning_rate)

    def losses(self, obs, action, next_obs):
        """(L_I, per-transition forward error 1/2 ||phi^ - phi||^2) of a batch, with a graph."""
        obs = torch.as_tensor(obs, dtype=torch.float32)
        next_obs = torch.as_tensor(next_obs, dtype=torch.float32)
        action = torch.as_tensor(action, dtype=torch.int64)
        phi, phi_next = self.encoder(obs), self.encoder(next_obs)
        logits = self.inverse(torch.cat((phi, phi_next), dim=-1))
        one_hot = F.one_hot(action, self.n_actions).to(torch.float32)
        phi_pred = self.forward(torch.cat((phi, one_hot), dim=-1))
        inverse_loss = F.cross_entropy(logits.reshape(-1, self.n_actions), action.reshape(-1))
        forward_error = 0.5 * (phi_pred - phi_next).square().sum(dim=-1)
        return inverse_loss, forward_error

    def intrinsic_rewards(self, obs, action, next_obs) -> torch.Tensor:
        """r_int of a batch (B,), without learning (CuriosityConfig.relabel)."""
        with torch.no_grad():
            return self.losses(obs, action, next_obs)[1]

    def intrinsic_reward(self, obs, action: int, next_obs) -> float:
        """r_int of one transition, before scaling. No learning happens."""
        return float(self.intrinsic_rewards(obs, action, next_obs))

    def update(self, batch) -> float:
        """One Adam step on (1 - beta) L_I + beta L_F over the batch; returns that loss."""
        inverse_loss, forward_error = self.losses(batch.obs, batch.action, batch.next_obs)
        loss = (1.0 - self.beta) * inverse_loss + self.beta * forward_error.mean()
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        return loss.item()

    def parts(self) -> dict:
        """What its state dict holds (`rnd.StateOfParts`)."""
        return {"nets": self.nets, "optimizer": self.optimizer}
