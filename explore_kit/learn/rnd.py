"""Random network distillation (Burda, Edwards, Storkey and Klimov, 2019), on the LiDAR scan.

Read it next to `explore_kit.learn.curiosity`. The paper's forward model predicts the next scan from
the scan and the action, and pays its error. RND predicts something that cannot change: the
output of a *fixed, randomly initialised* target network g on the next scan. A predictor f,
trained to match g on every scan the robot has replayed, matches it well on scans like those
and badly on new ones, so

    r_int = mean over the feature_size outputs of (f(S_t+1) - g(S_t+1))^2

is large where the robot has rarely been. Unlike the forward model's error, it does not stay
large where the next scan is merely hard to predict (the noisy-TV problem), because the target
is a deterministic function of the scan alone.

Networks: target and predictor are both obs_dim-64-64-feature_size MLPs (ReLU hidden layers,
CuriosityConfig.hidden_sizes and .feature_size), drawn from one seeded generator; only the
predictor is trained (Adam, CuriosityConfig.learning_rate). Departures from Burda et al.: their
predictor is deeper than the target, and they whiten the observations with running statistics;
LiDAR ranges already lie in [0, 1], so the scan goes in as it is.
"""

from __future__ import annotations

import copy

import torch
import torch.nn.functional as F

from explore_kit.learn.checkpoints import SavesStateDict
from explore_kit.learn.nets import MLP
from explore_kit.config import CuriosityConfig


class StateOfParts(SavesStateDict):
    """`state_dict` / `load_state_dict` of a curiosity module made of parts (nets and an
    optimizer, each with its own state dict), tagged with the module's name, `self.module`
    ("rnd", "icm"), so that a checkpoint of another module is refused. `NAME` names it in errors."""

    NAME = "curiosity module"

    def parts(self) -> dict:
        raise NotImplementedError

    def state_dict(self) -> dict:
        """{"module": its name, one entry per part} (copies)."""
        return {"module": self.module,
                **{name: copy.deepcopy(part.state_dict()) for name, part in self.parts().items()}}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        """Restore `state_dict()`; ValueError naming `source` if it is another module's or
        another size's."""
        check_module_state(state, self.module, source)
        try:
            for name, part in self.parts().items():
                part.load_state_dict(state[name])
        except (KeyError, RuntimeError, ValueError) as error:
            raise ValueError(f"{source} holds no {self.NAME} of these layer sizes "
                             f"({type(error).__name__}).") from None


class RND(StateOfParts):
    """The RND bonus and the training of its predictor, with `Curiosity`'s interface.

    config: CuriosityConfig (hidden_sizes, feature_size, learning_rate). seed: seeds the
    generator of both networks' initial weights (the global RNG is not touched). n_actions is
    accepted for the common interface; RND does not look at the action.
    """

    NAME = "RND module"

    module = "rnd"

    def __init__(self, config: CuriosityConfig, obs_dim: int = 200, seed: int = 0, n_actions: int = 3):
        self.config = config
        sizes = (obs_dim, *config.hidden_sizes, config.feature_size)
        generator = torch.Generator().manual_seed(seed)
        self.target = MLP(sizes, generator).requires_grad_(False)  # g: fixed forever
        self.predictor = MLP(sizes, generator)                       # f: trained
        self.optimizer = torch.optim.Adam(self.predictor.parameters(), lr=config.learning_rate)

    def errors(self, next_obs) -> torch.Tensor:
        """(f(S_t+1) - g(S_t+1))^2 averaged over the outputs: (B,) or () , no graph."""
        next_obs = torch.as_tensor(next_obs, dtype=torch.float32)
        with torch.no_grad():
            return (self.predictor(next_obs) - self.target(next_obs)).square().mean(dim=-1)

    def intrinsic_reward(self, obs, action: int, next_obs) -> float:
        """r_int of one transition, before scaling; only S_t+1 matters. No learning happens."""
        return float(self.errors(next_obs))

    def intrinsic_rewards(self, obs, action, next_obs) -> torch.Tensor:
        """r_int of a batch (B,), without learning (CuriosityConfig.relabel)."""
        return self.errors(next_obs)

    def update(self, batch) -> float:
        """One Adam step of the predictor towards the target on the batch's next scans;
        returns the loss (mean squared error over batch and outputs)."""
        next_obs = torch.as_tensor(batch.next_obs, dtype=torch.float32)
        loss = F.mse_loss(self.predictor(next_obs), self.target(next_obs))
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        return loss.item()

    def parts(self) -> dict:
        """What its state dict holds (`StateOfParts`)."""
        return {"target": self.target, "predictor": self.predictor, "optimizer": self.optimizer}


def check_module_state(state, module: str, source: str) -> None:
    """ValueError in one sentence if `state` is not a state dict of curiosity module `module`
    (the forward model's has no "module" key)."""
    found = state.get("module", "forward") if isinstance(state, dict) else None
    if found != module:
        what = f"the {found!r} curiosity module" if found else "no curiosity module"
        raise ValueError(f"{source} holds the state of {what}, not of {module!r}: train with the "
                         f"same CuriosityConfig.module as the run that wrote it.")
