"""Double DQN (Sec. II-E, III-F, IV-A): the TD targets, the TD loss and the agent.

The pieces, in the order a notebook meets them:

- `dqn_target` (Eq. 6) and `double_dqn_target` (Eq. 7): the two TD targets, side by side;
  `td_target` picks one (AgentConfig.target).
- `td_loss`: the Huber or squared TD error; `fast_q_update` one gradient step of it on the
  fast backend (one run, or K runs of a population at once).
- `epsilon_at`: the exploration rate of an episode; `epsilon_at_step` of an env step, for a
  run whose epsilon decays over env steps (AgentConfig.epsilon_decay_steps).
- `DDQNAgent`: epsilon-greedy `act`, one gradient step `update`, `sync_target`, `save`.

Its parts live next door: the networks in `explore_kit.learn.nets` (`MLP`, `QNetwork`,
`adam`), the replay memory in `explore_kit.learn.replay` (`ReplayBuffer`, `Batch`), saving
and loading in `explore_kit.learn.checkpoints` (`load_policy`).

Two backends, `AgentConfig.backend`, one agent. "torch" is the code to read: `nn.Sequential`
networks, `loss.backward()` and `torch.optim.Adam`, as in CleanRL's dqn.py. "fast", the default,
runs the same step inside the same methods with `explore_kit.learn.fast.flat_nets`: all weights of a net in
one flat tensor, the backward pass written out by hand, and an Adam of seven tensor ops on the
flat tensor. On these tiny nets torch's fixed per-call costs (autograd's bookkeeping, the
optimiser's machinery) outweigh the arithmetic, so the fast backend takes about half the time
per update: 0.55 ms against 1.1 ms for `DDQNAgent.update`, 0.44 against 0.93 ms for
`Curiosity.update` (2 shared cores, medians of 31 interleaved rounds of 100 updates; with
torch.optim.Adam's defaults instead of fused=True the torch backend takes 1.4 and 1.25 ms). It
trained the reference run in results/, so a seed gives that run's numbers bit for bit. Both
backends start from the same weights for a seed, give the same losses and weights up to
float32 rounding (about 1e-7 relative after 200 updates; fastnets says why the bits differ),
and read and write the same state dicts (keys layers.0.weight, layers.0.bias, ...; the Adam
moments in one flat form), so a checkpoint of one loads into the other and `load_policy` reads
both.

Torch settings for nets this small (one thread, denormals flushed to zero) are made in one
place, `explore_kit.learn.runtime.set_torch_for_small_nets()`, which training and evaluation call;
nothing is set at import. Results are bitwise reproducible for a seed on the same machine,
torch version, thread count, denormal setting and backend.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from explore_kit.config import AgentConfig, check_choice
from explore_kit.learn.checkpoints import SavesStateDict, q_network_sizes
from explore_kit.learn.fast import flat_nets as fastnets
from explore_kit.learn.nets import QNetwork, adam, as_float
from explore_kit.learn.replay import Batch

LOSSES = ("huber", "mse")
TARGETS = ("double", "dqn")   # AgentConfig.target: Eq. 7 (Double DQN) or Eq. 6 (DQN)


# --- targets and loss (Eq. 6, Eq. 7) --------------------------------------------------------------


def dqn_target(target_net: QNetwork, reward, next_obs, done, gamma: float) -> torch.Tensor:
    """The DQN target, Eq. 6: Y = R_t+1 + gamma * max_a Q(S_t+1, a; w_tar).

    The same network picks and evaluates the best next action, so noise in its estimates
    pushes Y up (the overestimation of Sec. II-B). (1 - done) drops the bootstrap term at a
    terminal state. reward (B,), next_obs (B, n_inputs), done (B,) in {0, 1}; returns Y (B,)
    in reward units, without an autograd graph (a target is held fixed). A population passes
    K runs at once: a `fastnets.StackedMLP` and (K, B) stacks, Y (K, B); actions are the
    last dimension.
    """
    reward, next_obs, done = as_float(reward), as_float(next_obs), as_float(done)
    next_value = target_net.predict(next_obs).max(dim=-1).values
    return reward + gamma * (1.0 - done) * next_value


def double_dqn_target(online_net: QNetwork, target_net: QNetwork, reward, next_obs, done,
                      gamma: float) -> torch.Tensor:
    """The Double DQN target, Eq. 7:

        Y = R_t+1 + gamma * Q(S_t+1, argmax_a Q(S_t+1, a; w_t); w'_t)

    The online net (weights w_t) selects the best next action, the target net (w'_t)
    evaluates it. (1 - done) drops the bootstrap term at a terminal state (a collision ends the
    episode); a truncated episode still bootstraps. reward (B,), next_obs (B, n_inputs),
    done (B,) in {0, 1}; returns Y (B,) in reward units, without an autograd graph. As
    `dqn_target`, K runs at once with StackedMLPs and (K, B) stacks.
    """
    reward, next_obs, done = as_float(reward), as_float(next_obs), as_float(done)
    best_next_action = online_net.predict(next_obs).argmax(dim=-1, keepdim=True)
    next_value = target_net.predict(next_obs).gather(-1, best_next_action).squeeze(-1)
    return reward + gamma * (1.0 - done) * next_value


def td_target(kind: str, online_net, target_net, reward, next_obs, done,
              gamma: float) -> torch.Tensor:
    """The target Y of AgentConfig.target `kind`: "double" (the paper's) `double_dqn_target`,
    Eq. 7; "dqn" `dqn_target`, Eq. 6. Shapes as those take them; reward units."""
    if kind == "dqn":
        return dqn_target(target_net, reward, next_obs, done, gamma)
    return double_dqn_target(online_net, target_net, reward, next_obs, done, gamma)


def td_loss(q: torch.Tensor, target: torch.Tensor, loss: str = "huber") -> torch.Tensor:
    """The TD loss over a batch, a 0-d tensor (call .backward() on it).

    q: Q(S_t, A_t; w) of the batch (B,); target: Y of Eq. 7 (B,), both in reward units.
    loss "huber": mean of 0.5 d^2 where |d| <= 1, |d| - 0.5 elsewhere (d = q - Y), so the
    gradient is d clipped to [-1, 1]: DQN's error clipping (Mnih et al., 2015). A -100 collision
    then moves the weights no harder than any other large error. loss "mse": mean of d^2.
    (`fastnets.td_loss_grad` is its gradient with respect to q, by hand.)
    K runs at once: q and target (K, B) give the loss of each run, (K,), the mean of its row.
    """
    if loss not in LOSSES:
        raise ValueError(f"Unknown TD loss {loss!r}: use 'huber' or 'mse'.")
    if q.dim() == 2:  # a stack of K runs: each run's own mean over its B rows
        if loss == "huber":
            return F.huber_loss(q, target, delta=1.0, reduction="none").mean(dim=1)
        return F.mse_loss(q, target, reduction="none").mean(dim=1)
    if loss == "huber":
        return F.huber_loss(q, target, delta=1.0)
    return F.mse_loss(q, target)


def fast_q_update(layers, optimizer, obs: torch.Tensor, action: torch.Tensor,
                  target: torch.Tensor, loss: str) -> torch.Tensor:
    """One fast-backend gradient step on td_loss(Q(S_t, A_t; w), Y); returns the loss.

    layers: a `fastnets.FlatMLP` with its `fastnets.Adam` (one run: obs (B, n_inputs),
    action and target (B,), a 0-d loss), or a `fastnets.StackedMLP` with its
    `fastnets.StackedAdam` (K runs: (K, B, n_inputs), (K, B), a loss per run (K,)).
    Only the Q-value of the action taken gets a gradient (`fastnets.td_loss_grad`).
    """
    activations = layers.activations(obs)
    action = action.unsqueeze(-1)
    q = activations[-1].gather(-1, action).squeeze(-1)  # Q(S_t, A_t)
    losses = td_loss(q, target, loss)
    grad_q = fastnets.td_loss_grad(q, target, loss)
    layers.backward(activations, torch.zeros_like(activations[-1]).scatter_(
        -1, action, grad_q.unsqueeze(-1)))
    optimizer.step()
    return losses


# --- the agent ----------------------------------------------------------------------------------


def epsilon_at(episode: int, config: AgentConfig) -> float:
    """Exploration rate of an episode: linear from epsilon_start to epsilon_end over
    epsilon_decay_episodes, then constant (the paper gives no schedule)."""
    if config.epsilon_decay_episodes <= 0:
        return config.epsilon_end
    progress = min(1.0, episode / config.epsilon_decay_episodes)
    return config.epsilon_start + progress * (config.epsilon_end - config.epsilon_start)


def epsilon_at_step(step: int, config: AgentConfig) -> float:
    """Exploration rate of the action at env step `step` of a run (from 0, counted over all its
    episodes): linear from epsilon_start to epsilon_end over epsilon_decay_steps [env steps],
    then constant. ValueError if the config decays over episodes (epsilon_decay_steps None)."""
    if config.epsilon_decay_steps is None:
        raise ValueError("epsilon_at_step needs AgentConfig.epsilon_decay_steps; this config "
                         "decays epsilon over episodes (epsilon_at).")
    if config.epsilon_decay_steps <= 0:
        return config.epsilon_end
    progress = min(1.0, step / config.epsilon_decay_steps)
    return config.epsilon_start + progress * (config.epsilon_end - config.epsilon_start)


class DDQNAgent(SavesStateDict):
    """Double DQN (Sec. II-E): an online Q-network trained by Adam, a target network that copies
    it every few episodes (`sync_target`), epsilon-greedy actions.

    config: AgentConfig (Table I; config.backend picks "torch" or "fast", see the module
    docstring). obs_dim: ranges per scan. n_actions: 3.
    seed: seeds the torch.Generator of the initial weights (same seed, same weights, bit for
    bit, whatever the backend); the global torch RNG is not touched.
    """

    def __init__(self, config: AgentConfig, obs_dim: int = 200, n_actions: int = 3, seed: int = 0):
        check_choice(config.loss, LOSSES, "AgentConfig.loss")
        self.target_kind = check_choice(config.target, TARGETS, "AgentConfig.target")
        self.config, self.backend = config, fastnets.check_backend(config.backend)
        self.obs_dim, self.n_actions, self.gamma = int(obs_dim), int(n_actions), config.gamma
        generator = torch.Generator().manual_seed(seed)
        self.online = QNetwork(obs_dim, n_actions, config.hidden_sizes, generator, self.backend)
        self.target = QNetwork(obs_dim, n_actions, config.hidden_sizes, generator, self.backend)
        self.sync_target()  # the target net starts as a copy of the online net
        self.optimizer = adam(self.online, config.learning_rate, self.backend)

    # acting

    def q_values(self, obs) -> np.ndarray:
        """Q(s, a; w) of the online net for one scan, one value per action (reward units)."""
        return self.online.predict(as_float(obs)).numpy().copy()

    def greedy(self, obs) -> int:
        """argmax_a Q(s, a; w) for one scan (200 ranges in [0, 1])."""
        return int(self.online.predict(as_float(obs)).argmax())

    def act(self, obs, epsilon: float, rng: np.random.Generator) -> int:
        """Epsilon-greedy: a uniformly random action with probability epsilon, else greedy."""
        if rng.random() < epsilon:
            return int(rng.integers(self.n_actions))
        return self.greedy(obs)

    # learning

    def td_target(self, reward, next_obs, done) -> torch.Tensor:
        """The target Y that `update` regresses on, for both backends; (B,) reward units.

        AgentConfig.target "double" (the default, the paper's): Eq. 7, `double_dqn_target`
        (the online net picks the next action, the target net values it). "dqn": Eq. 6,
        `dqn_target` (the target net does both), to compare the two on the robot.
        """
        return td_target(self.target_kind, self.online, self.target, reward, next_obs, done,
                         self.gamma)

    def dqn_target(self, reward, next_obs, done) -> torch.Tensor:
        """Eq. 6 with this agent's target net, for comparison (see `dqn_target`)."""
        return dqn_target(self.target, reward, next_obs, done, self.gamma)

    def update(self, batch: Batch) -> float:
        """One gradient step of the online net on a replay batch; returns the TD loss.

        Minimises td_loss(Q(S_t, A_t; w), Y) with Y from `td_target` (Eq. 7, or Eq. 6 with
        AgentConfig.target "dqn"; config.loss: "huber", DQN's error clipping, or "mse"). Only
        the online net changes.
        """
        target = self.td_target(batch.reward, batch.next_obs, batch.done)  # no graph: Y is fixed
        if self.backend == "fast":
            return self._fast_update(batch, target)
        q = self.online(batch.obs).gather(1, batch.action.unsqueeze(1)).squeeze(1)  # Q(S_t, A_t)
        loss = td_loss(q, target, self.config.loss)
        self.optimizer.zero_grad()
        loss.backward()
        self.optimizer.step()
        return loss.item()

    def _fast_update(self, batch: Batch, target: torch.Tensor) -> float:
        """`update` on the fast backend: the same loss, its gradient by hand (fastnets)."""
        return float(fast_q_update(self.online.layers, self.optimizer, batch.obs, batch.action,
                                   target, self.config.loss))

    def sync_target(self) -> None:
        """w' <- w: copy the online weights into the target network (every 7 episodes)."""
        self.target.load_state_dict(self.online.state_dict())

    # saving

    def state_dict(self) -> dict:
        """{"online", "target": QNetwork state_dicts, "optimizer": Adam state} (copies), the
        same for both backends."""
        return {"online": _copy(self.online.state_dict()),
                "target": _copy(self.target.state_dict()),
                "optimizer": fastnets.adam_state_dict(self.optimizer)}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        """Restore `state_dict()` (of either backend); ValueError naming `source` if it does
        not fit this agent."""
        if not isinstance(state, dict) or not {"online", "target", "optimizer"} <= state.keys():
            raise ValueError(f"{source} is not a DDQNAgent state: expected keys 'online', "
                             f"'target' and 'optimizer'.")
        for name in ("online", "target"):
            sizes = q_network_sizes(state[name], f"{source} ['{name}']")
            if sizes != self.online.sizes:
                raise ValueError(f"{source} holds a {name} Q-network of layer sizes {sizes}, "
                                 f"but this agent's are {self.online.sizes}.")
        fastnets.load_adam_state_dict(self.optimizer, state["optimizer"], f"{source} ['optimizer']")
        self.online.load_state_dict(state["online"])
        self.target.load_state_dict(state["target"])


def _copy(state: dict) -> dict:
    """A state_dict whose tensors own their memory (not views of a FlatMLP's flat tensor)."""
    return {key: value.detach().clone() for key, value in state.items()}
