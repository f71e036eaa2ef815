"""Double DQN (Sec. II-E, III-F, IV-A): the Q-network, the replay memory and the agent.

The pieces, in the order a notebook meets them:

- `QNetwork`: Q(s, .; w), 200 LiDAR ranges in, 3 Q-values out (200-64-64-3, Sec. III-F).
- `ReplayBuffer`: the experience replay memory (ERM) of (S_t, A_t, R_t, S_t+1, done).
- `dqn_target` (Eq. 6) and `double_dqn_target` (Eq. 7): the two TD targets, side by side.
- `td_loss`: Huber or squared TD error and its gradient.
- `DDQNAgent`: epsilon-greedy `act`, one gradient step `update`, `sync_target`, `save`.
- `load_policy`: a saved Q-network back, ready for a greedy test run.

Speed. Training takes one gradient step of each network per env step (Sec. IV-A), so on one CPU
core the nets must cost well under a millisecond per step. On nets this small, torch's fixed
per-call costs outweigh the arithmetic: autograd's bookkeeping costs more than the matrix
products, `torch.optim.Adam` spends 50-170 us per step in Python machinery, and even a
`no_grad` block costs microseconds. So `FlatMLP` keeps all weights of a network in one flat
tensor (Adam is then seven tensor ops, class `Adam`), writes out the backward pass by hand (the
chain rule in four lines), and runs its fast paths (`predict`, `activations`) on detached views
of the weights, which autograd ignores without any context manager. One `DDQNAgent.update`
takes about half the time of the same step with autograd and torch.optim.Adam, and gives the
same numbers (the tests check it step for step). The networks are still ordinary `nn.Module`s:
`net(x)` runs with autograd as usual.

Two settings are the caller's job, once, before training (neither is set at import):

    torch.set_num_threads(1)        # small matrices: extra threads cost more than they give,
                                    # and on a busy machine a waiting thread stalls every op
    torch.set_flush_denormal(True)  # with zero gradients (dead ReLU units) Adam's first moment
                                    # decays into denormal floats and, by rounding, stays there;
                                    # the CPU handles those many times slower

Results are bitwise reproducible for a seed on the same machine, torch version, thread count
and denormal setting.
"""

from __future__ import annotations

import errno
import math
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .config import AgentConfig

LOSSES = ("huber", "mse")


# --- networks -----------------------------------------------------------------------------------


def _views(flat: torch.Tensor, shapes: Sequence[tuple[int, ...]]) -> list[torch.Tensor]:
    """Consecutive views of a 1-D tensor with the given shapes (they share its memory)."""
    views, offset = [], 0
    for shape in shapes:
        size = math.prod(shape)
        views.append(flat[offset:offset + size].view(shape))
        offset += size
    return views


def _linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """x W^T + b for one input vector x (n_in,) or a batch (B, n_in): one torch op either way
    (F.linear on a vector costs several)."""
    if x.dim() == 1:
        return torch.addmv(bias, weight, x)
    return torch.addmm(bias, x, weight.t())


class FlatMLP(nn.Module):
    """A fully connected network, ReLU after every hidden layer, linear output layer.

    The layers are ordinary `nn.Linear`s, so `print(net)`, `net(x)` (with autograd) and
    `net.state_dict()` work as usual, but all their weights and biases are views into one flat
    tensor `flat_params`, and `backward` writes dLoss/dparams into the matching views of
    `flat_grads`. `predict` and `activations` run the same layers on detached views of the same
    memory: no autograd graph, no context manager, fewer microseconds. Copy weights with
    `flat_params.copy_` or `load_state_dict`; `.to()`, `deepcopy` and `load_state_dict(...,
    assign=True)` would replace the views and cut them off from the flat tensors.

    sizes: layer widths from input to output, e.g. (200, 64, 64, 3).
    generator: torch.Generator for the initial weights (None: torch's global generator).
    """

    def __init__(self, sizes: Sequence[int], generator: torch.Generator | None = None):
        super().__init__()
        self.sizes = tuple(int(size) for size in sizes)
        if len(self.sizes) < 2 or min(self.sizes) < 1:
            raise ValueError(f"An MLP needs at least two positive layer sizes, got {self.sizes}.")
        shapes = []
        for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:]):
            shapes += [(n_out, n_in), (n_out,)]
        n_params = sum(math.prod(shape) for shape in shapes)
        self.flat_params = torch.zeros(n_params)
        self.flat_grads = torch.zeros(n_params)
        params, grads = _views(self.flat_params, shapes), _views(self.flat_grads, shapes)
        self.weight_grads, self.bias_grads = grads[0::2], grads[1::2]
        self.layers = nn.ModuleList()
        for weight, bias in zip(params[0::2], params[1::2]):
            layer = nn.utils.skip_init(nn.Linear, weight.shape[1], weight.shape[0])
            layer.weight, layer.bias = nn.Parameter(weight), nn.Parameter(bias)
            self.layers.append(layer)
        # The same Parameters in plain lists (nn.Module attribute lookups cost microseconds),
        # and detached views of them, which autograd ignores.
        self.weights = [layer.weight for layer in self.layers]
        self.biases = [layer.bias for layer in self.layers]
        self.weight_data = [weight.detach() for weight in self.weights]
        self.bias_data = [bias.detach() for bias in self.biases]
        self.reset_parameters(generator)

    @torch.no_grad()
    def reset_parameters(self, generator: torch.Generator | None = None) -> None:
        """torch's default nn.Linear init, drawn from `generator`: weights and biases uniform
        in [-1/sqrt(n_in), 1/sqrt(n_in)]."""
        for layer in self.layers:
            bound = 1.0 / math.sqrt(layer.in_features)
            layer.weight.uniform_(-bound, bound, generator=generator)
            layer.bias.uniform_(-bound, bound, generator=generator)

    @staticmethod
    def _layer_outputs(x: torch.Tensor, weights, biases) -> list[torch.Tensor]:
        """[x, h_1, ..., h_L] with h_k = ReLU(h_{k-1} W_k^T + b_k), the last layer linear."""
        outputs = [x]
        last = len(weights) - 1
        for index, (weight, bias) in enumerate(zip(weights, biases)):
            x = _linear(x, weight, bias)
            if index < last:
                x = torch.relu(x)
            outputs.append(x)
        return outputs

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The network output for input x (shape (n_in,) or (B, n_in)), with autograd."""
        return self._layer_outputs(x, self.weights, self.biases)[-1]

    def activations(self, x: torch.Tensor) -> list[torch.Tensor]:
        """The output of every layer for input x (shape (n_in,) or (B, n_in)), without an
        autograd graph: [x, h_1, ..., h_L], as `backward` needs them."""
        return self._layer_outputs(x, self.weight_data, self.bias_data)

    def predict(self, x: torch.Tensor) -> torch.Tensor:
        """The network output for input x, without an autograd graph (same numbers as net(x))."""
        return self._layer_outputs(x, self.weight_data, self.bias_data)[-1]

    def backward(self, activations: list[torch.Tensor], grad_output: torch.Tensor) -> None:
        """Backpropagation by hand: write dL/dW and dL/db of every layer into `flat_grads`.

        activations: `self.activations(x)` for a batch x of shape (B, n_in).
        grad_output: dL/dy for the network output y, shape (B, n_out).
        For a layer y = h W^T + b whose input h = ReLU(z) comes from the layer below:
            dL/dW = (dL/dy)^T h,   dL/db = sum over the batch of dL/dy,
            dL/dh = (dL/dy) W,     dL/dz = dL/dh * ReLU'(z), with ReLU'(z) = 1 if h > 0 else 0.
        The gradients overwrite `flat_grads` (no accumulation, nothing to zero).
        """
        grad = grad_output
        for index in reversed(range(len(self.weights))):
            layer_input = activations[index]
            torch.mm(grad.t(), layer_input, out=self.weight_grads[index])
            torch.sum(grad, dim=0, out=self.bias_grads[index])
            if index > 0:
                grad = grad.mm(self.weight_data[index])
                grad.mul_(layer_input.sign())  # h = ReLU(z) >= 0, so sign(h) is ReLU'(z)


class QNetwork(FlatMLP):
    """Q(s, .; w): the LiDAR scan s in, one Q-value per action out (Sec. III-F).

    200 inputs (ranges in [0, 1]), hidden layers of 64 and 64 ReLU units, 3 linear outputs
    (0 forward, 1 left, 2 right). Q-values are in reward units (Eq. 8: -100 per collision).
    """

    def __init__(self, n_inputs: int = 200, n_actions: int = 3,
                 hidden_sizes: Sequence[int] = (64, 64), generator: torch.Generator | None = None):
        super().__init__((n_inputs, *hidden_sizes, n_actions), generator)
        self.n_inputs, self.n_actions = int(n_inputs), int(n_actions)
        self.hidden_sizes = tuple(self.sizes[1:-1])


class Adam:
    """Adam (Kingma & Ba, 2015) on one flat parameter tensor, computed as torch.optim.Adam does:

        m <- b1 m + (1 - b1) g,         v <- b2 v + (1 - b2) g^2          (t-th step)
        params <- params - lr * (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps)

    params, grads: 1-D tensors of the same length (a FlatMLP's flat_params and flat_grads).
    lr: learning rate alpha (Table I: 0.002).
    """

    def __init__(self, params: torch.Tensor, grads: torch.Tensor, lr: float,
                 betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
        self.params, self.grads = params, grads
        self.lr, self.betas, self.eps = float(lr), betas, float(eps)
        self.steps = 0
        self.exp_avg = torch.zeros_like(params)     # m: first moment of the gradient
        self.exp_avg_sq = torch.zeros_like(params)  # v: second moment of the gradient
        self._denominator = torch.zeros_like(params)

    def step(self) -> None:
        """One Adam step with the gradients now in `grads`."""
        beta1, beta2 = self.betas
        self.steps += 1
        self.exp_avg.lerp_(self.grads, 1.0 - beta1)
        self.exp_avg_sq.mul_(beta2).addcmul_(self.grads, self.grads, value=1.0 - beta2)
        bias_correction1 = 1.0 - beta1 ** self.steps
        bias_correction2 = 1.0 - beta2 ** self.steps
        torch.sqrt(self.exp_avg_sq, out=self._denominator)
        self._denominator.div_(math.sqrt(bias_correction2)).add_(self.eps)
        self.params.addcdiv_(self.exp_avg, self._denominator, value=-self.lr / bias_correction1)

    def state_dict(self) -> dict:
        """The step count and both moments (copies)."""
        return {"steps": self.steps, "exp_avg": self.exp_avg.clone(),
                "exp_avg_sq": self.exp_avg_sq.clone()}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        """Restore `state_dict()`; ValueError naming `source` if it does not fit."""
        moments = [state.get(key) if isinstance(state, dict) else None
                   for key in ("exp_avg", "exp_avg_sq")]
        if not isinstance(state, dict) or not isinstance(state.get("steps"), int) or any(
                not isinstance(m, torch.Tensor) or m.shape != self.params.shape for m in moments):
            raise ValueError(
                f"{source} holds no Adam state for {self.params.numel()} parameters: expected "
                f"keys 'steps', 'exp_avg', 'exp_avg_sq' as written by Adam.state_dict().")
        self.steps = state["steps"]
        self.exp_avg.copy_(moments[0])
        self.exp_avg_sq.copy_(moments[1])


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

    def sample(self, batch_size: int) -> Batch:
        """`batch_size` transitions drawn uniformly, with replacement, by `rng`."""
        if self.size == 0:
            raise ValueError("Cannot sample from an empty replay buffer: add transitions first.")
        index = self.rng.integers(0, self.size, size=batch_size)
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
    in reward units.
    """
    reward, next_obs, done = _as_float(reward), _as_float(next_obs), _as_float(done)
    next_value = target_net.predict(next_obs).max(dim=1).values
    return reward + gamma * (1.0 - done) * next_value


def double_dqn_target(online_net: QNetwork, target_net: QNetwork, reward, next_obs, done,
                      gamma: float) -> torch.Tensor:
    """The Double DQN target, Eq. 7:

        Y = R_t+1 + gamma * Q(S_t+1, argmax_a Q(S_t+1, a; w_t); w'_t)

    The online net (weights w_t) selects the best next action, the target net (w'_t)
    evaluates it. (1 - done) drops the bootstrap term at a terminal state (a collision ends the
    episode); a truncated episode still bootstraps. reward (B,), next_obs (B, n_inputs),
    done (B,) in {0, 1}; returns Y (B,) in reward units.
    """
    reward, next_obs, done = _as_float(reward), _as_float(next_obs), _as_float(done)
    best_next_action = online_net.predict(next_obs).argmax(dim=1, keepdim=True)
    next_value = target_net.predict(next_obs).gather(1, best_next_action).squeeze(1)
    return reward + gamma * (1.0 - done) * next_value


def td_loss(q: torch.Tensor, target: torch.Tensor, loss: str = "huber"):
    """The TD loss over a batch and its gradient with respect to q.

    q: Q(S_t, A_t; w) of the batch (B,); target: Y of Eq. 7 (B,), both in reward units.
    loss "huber": mean of 0.5 d^2 where |d| <= 1, |d| - 0.5 elsewhere (d = q - Y), so the
    gradient is d clipped to [-1, 1]: DQN's error clipping (Mnih et al., 2015). A -100 collision
    then moves the weights no harder than any other large error. loss "mse": mean of d^2.
    Returns (loss, dloss/dq), the loss as a 0-d tensor, the gradient (B,).
    """
    error = q - target
    if loss == "huber":
        return F.huber_loss(q, target, delta=1.0), error.clamp(-1.0, 1.0).div_(error.numel())
    if loss == "mse":
        return F.mse_loss(q, target), error.mul(2.0 / error.numel())
    raise ValueError(f"Unknown TD loss {loss!r}: use 'huber' or 'mse'.")


def _as_float(x) -> torch.Tensor:
    """A float32 tensor of x (numpy arrays and float32 tensors are not copied)."""
    return torch.as_tensor(x, dtype=torch.float32)


# --- the agent ----------------------------------------------------------------------------------


class DDQNAgent:
    """Double DQN (Sec. II-E): an online Q-network trained by Adam, a target network that copies
    it every few episodes (`sync_target`), epsilon-greedy actions.

    config: AgentConfig (Table I). obs_dim: ranges per scan. n_actions: 3.
    seed: seeds the torch.Generator of the initial weights (same seed, same weights, bit for
    bit); the global torch RNG is not touched.
    """

    def __init__(self, config: AgentConfig, obs_dim: int = 200, n_actions: int = 3, seed: int = 0):
        if config.loss not in LOSSES:
            raise ValueError(f"Unknown AgentConfig.loss {config.loss!r}: use 'huber' or 'mse'.")
        self.config = config
        self.obs_dim, self.n_actions, self.gamma = int(obs_dim), int(n_actions), config.gamma
        generator = torch.Generator().manual_seed(seed)
        self.online = QNetwork(obs_dim, n_actions, config.hidden_sizes, generator)
        self.target = QNetwork(obs_dim, n_actions, config.hidden_sizes, generator)
        self.sync_target()  # the target net starts as a copy of the online net
        self.optimizer = Adam(self.online.flat_params, self.online.flat_grads, config.learning_rate)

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
        """Eq. 7 with this agent's nets and gamma (see `double_dqn_target`); (B,) reward units."""
        return double_dqn_target(self.online, self.target, reward, next_obs, done, self.gamma)

    def dqn_target(self, reward, next_obs, done) -> torch.Tensor:
        """Eq. 6 with this agent's target net, for comparison (see `dqn_target`)."""
        return dqn_target(self.target, reward, next_obs, done, self.gamma)

    def update(self, batch: Batch) -> float:
        """One gradient step of the online net on a replay batch; returns the TD loss.

        Minimises td_loss(Q(S_t, A_t; w), Y) with Y from Eq. 7 (config.loss: "huber", DQN's
        error clipping, or "mse"). Only the online net changes.
        """
        target = self.td_target(batch.reward, batch.next_obs, batch.done)
        activations = self.online.activations(batch.obs)
        q_all = activations[-1]
        action = batch.action.unsqueeze(1)
        q = q_all.gather(1, action).squeeze(1)
        loss, grad_q = td_loss(q, target, self.config.loss)
        # Only the Q-value of the action taken gets a gradient.
        grad_output = torch.zeros_like(q_all).scatter_(1, action, grad_q.unsqueeze(1))
        self.online.backward(activations, grad_output)
        self.optimizer.step()
        return float(loss)

    def sync_target(self) -> None:
        """w' <- w: copy the online weights into the target network (every 7 episodes)."""
        self.target.flat_params.copy_(self.online.flat_params)

    # saving

    def state_dict(self) -> dict:
        """{"online", "target": QNetwork state_dicts, "optimizer": Adam state} (copies)."""
        return {"online": _copy(self.online.state_dict()),
                "target": _copy(self.target.state_dict()),
                "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        """Restore `state_dict()`; ValueError naming `source` if it does not fit this agent."""
        if not isinstance(state, dict) or not {"online", "target", "optimizer"} <= state.keys():
            raise ValueError(f"{source} is not a DDQNAgent state: expected keys 'online', "
                             f"'target' and 'optimizer'.")
        for name in ("online", "target"):
            sizes = q_network_sizes(state[name], f"{source} ['{name}']")
            if sizes != self.online.sizes:
                raise ValueError(f"{source} holds a {name} Q-network of layer sizes {sizes}, "
                                 f"but this agent's are {self.online.sizes}.")
        self.online.load_state_dict(state["online"])
        self.target.load_state_dict(state["target"])
        self.optimizer.load_state_dict(state["optimizer"], f"{source} ['optimizer']")

    def save(self, path) -> None:
        """Write `state_dict()` to `path` with torch.save (read back with `load_policy`).

        OSError naming `path` if it cannot be written: torch.save reports a full disk as a
        RuntimeError from its zip writer ("unexpected pos ..."), which says neither.
        """
        try:
            torch.save(self.state_dict(), path)
        except RuntimeError as error:
            raise OSError(errno.EIO, f"torch.save could not write the checkpoint (is the disk "
                                     f"full?)", str(path)) from error

    def load(self, path) -> None:
        """Restore a file written by `save`; FileNotFoundError or ValueError naming the file."""
        self.load_state_dict(read_checkpoint(path), f"Checkpoint {path}")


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


def load_policy(path, n_inputs: int | None = 200, n_actions: int | None = 3) -> QNetwork:
    """The online Q-network of a file written by `DDQNAgent.save` (or a bare QNetwork
    state_dict), with the hidden layer sizes read from the file.

    n_inputs: the ranges per scan the env gives (EnvConfig().n_beams = 200); n_actions: the
    env's actions (3: forward, left, right); None skips that check.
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
    net = QNetwork(sizes[0], sizes[-1], sizes[1:-1], generator=torch.Generator())
    net.load_state_dict(state)
    return net.eval()
