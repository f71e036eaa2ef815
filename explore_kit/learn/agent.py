"""Double DQN (Sec. II-E, III-F, IV-A): the Q-network, the replay memory and the agent.

The pieces, in the order a notebook meets them:

- `MLP`: nn.Sequential(Linear, ReLU, Linear, ReLU, Linear), weights drawn from a seeded generator.
- `QNetwork`: Q(s, .; w), 200 LiDAR ranges in, 3 Q-values out (200-64-64-3, Sec. III-F).
- `ReplayBuffer`: the experience replay memory (ERM) of (S_t, A_t, R_t, S_t+1, done).
- `dqn_target` (Eq. 6) and `double_dqn_target` (Eq. 7): the two TD targets, side by side.
- `td_loss`: the Huber or squared TD error.
- `DDQNAgent`: epsilon-greedy `act`, one gradient step `update`, `sync_target`, `save`.
- `load_policy`: a saved Q-network back, ready for a greedy test run.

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

import errno
import math
from collections import OrderedDict
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from explore_kit.learn.fast import flat_nets as fastnets
from explore_kit.config import AgentConfig, check_choice

LOSSES = ("huber", "mse")
TARGETS = ("double", "dqn")   # AgentConfig.target: Eq. 7 (Double DQN) or Eq. 6 (DQN)


# --- networks -----------------------------------------------------------------------------------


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


# --- replay memory ------------------------------------------------------------------------------


class Batch(NamedTuple):
    """A minibatch of transitions as torch tensors, B rows each."""

    obs: torch.Tensor
    """S_t, LiDAR ranges in [0, 1], float32 (B, obs_dim)."""
    action: torch.Tensor
    """A_t, action index, int64 (B,)."""
    reward: torch.Tensor
    """R_t+1, reward units, float32 (B,)."""
    next_obs: torch.Tensor
    """S_t+1, float32 (B, obs_dim)."""
    done: torch.Tensor
    """1.0 where S_t+1 is terminal (collision), else 0.0, float32 (B,)."""


class ReplayBuffer:
    """The experience replay memory (ERM, Sec. II-D, IV-A): the last `capacity` transitions.

    Arrays are allocated once; when full, each new transition overwrites the oldest.
    capacity: transitions kept (Table I: 20,000). obs_dim: ranges per scan (200).
    rng: the numpy Generator that draws the minibatch indices.
    """

    def __init__(self, capacity: int, obs_dim: int, rng: np.random.Generator):
        if capacity < 1:
            raise ValueError(f"Replay buffer capacity must be at least 1, got {capacity}.")
        self.capacity, self.obs_dim, self.rng = int(capacity), int(obs_dim), rng
        self.obs = np.zeros((self.capacity, self.obs_dim), dtype=np.float32)
        self.action = np.zeros(self.capacity, dtype=np.int64)
        self.reward = np.zeros(self.capacity, dtype=np.float32)
        self.next_obs = np.zeros((self.capacity, self.obs_dim), dtype=np.float32)
        self.done = np.zeros(self.capacity, dtype=np.float32)
        self.next_index = 0  # where the next transition goes
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action: int, reward: float, next_obs, terminated: bool) -> None:
        """Store one transition (S_t, A_t, R_t+1, S_t+1, done).

        terminated: True only when the episode ended in a terminal state (a collision). An
        episode cut at the step limit is truncated, not terminated: its S_t+1 still has a
        future, so its TD target must bootstrap, and `terminated` must be False.
        """
        i = self.next_index
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.done[i] = float(terminated)
        self.next_index = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def draw(self, batch_size: int) -> np.ndarray:
        """The indices of `batch_size` stored transitions, uniform, with replacement, by `rng`
        (what `sample` takes; a population copies those rows into its stacked batch)."""
        if self.size == 0:
            raise ValueError("Cannot sample from an empty replay buffer: add transitions first.")
        return self.rng.integers(0, self.size, size=batch_size)

    def sample(self, batch_size: int) -> Batch:
        """`batch_size` transitions drawn uniformly, with replacement, by `rng`."""
        index = self.draw(batch_size)
        # Fancy indexing copies, so torch.from_numpy can share those copies without another one.
        return Batch(torch.from_numpy(self.obs[index]), torch.from_numpy(self.action[index]),
                     torch.from_numpy(self.reward[index]), torch.from_numpy(self.next_obs[index]),
                     torch.from_numpy(self.done[index]))

    def state_dict(self) -> dict:
        """The stored transitions and write position, as tensors (for torch.save)."""
        arrays = {name: torch.from_numpy(getattr(self, name).copy())
                  for name in ("obs", "action", "reward", "next_obs", "done")}
        return {**arrays, "next_index": self.next_index, "size": self.size}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        """Restore `state_dict()`; ValueError naming `source` if it does not fit this buffer."""
        expected = {"obs": self.obs.shape, "action": self.action.shape, "reward": self.reward.shape,
                    "next_obs": self.next_obs.shape, "done": self.done.shape}
        for name, shape in expected.items():
            value = state.get(name) if isinstance(state, dict) else None
            if not isinstance(value, torch.Tensor) or tuple(value.shape) != shape:
                raise ValueError(f"{source} holds no replay buffer of capacity {self.capacity} "
                                 f"and obs_dim {self.obs_dim}: key '{name}' should have shape "
                                 f"{shape}.")
        for name in expected:
            getattr(self, name)[:] = state[name].numpy()
        self.next_index, self.size = int(state["next_index"]), int(state["size"])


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
    reward, next_obs, done = _as_float(reward), _as_float(next_obs), _as_float(done)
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
    reward, next_obs, done = _as_float(reward), _as_float(next_obs), _as_float(done)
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


def _as_float(x) -> torch.Tensor:
    """A float32 tensor of x (numpy arrays and float32 tensors are not copied)."""
    return torch.as_tensor(x, dtype=torch.float32)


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


# --- the agent ----------------------------------------------------------------------------------


def epsilon_at(episode: int, config: AgentConfig) -> float:
    """Exploration rate of an episode: linear from epsilon_start to epsilon_end over
    epsilon_decay_episodes, then constant (the paper gives no schedule)."""
    if config.epsilon_decay_episodes <= 0:
        return config.epsilon_end
    progress = min(1.0, episode / config.epsilon_decay_episodes)
    return config.epsilon_start + progress * (config.epsilon_end - config.epsilon_start)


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
        return self.online.predict(_as_float(obs)).numpy().copy()

    def greedy(self, obs) -> int:
        """argmax_a Q(s, a; w) for one scan (200 ranges in [0, 1])."""
        return int(self.online.predict(_as_float(obs)).argmax())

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


# --- checkpoints ----------------------------------------------------------------------------------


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
