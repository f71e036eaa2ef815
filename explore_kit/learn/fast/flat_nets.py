"""The fast backend (AgentConfig.backend = "fast"): flat weight tensors, a hand-written backward
pass and an Adam of seven tensor ops.

`DDQNAgent` and `Curiosity` (explore_kit.learn.agent, explore_kit.learn.curiosity) train with either
backend; this module holds what the fast one runs inside their methods. Why it exists: on nets
of 64 units torch's fixed per-call costs outweigh the arithmetic. Autograd's bookkeeping costs
more than the matrix products, a `torch.optim.Adam` step spends tens of microseconds in Python
machinery (state lookups, checks, one call per parameter tensor), and even a `no_grad` block
costs microseconds. So `FlatMLP` keeps all weights of a network in one flat
tensor (Adam is then seven tensor ops on it, class `Adam`), writes out the backward pass by
hand (the chain rule in four lines) and runs its fast paths (`predict`, `activations`) on
detached views of the weights, which autograd ignores without any context manager.

Same numbers as the autograd backend, and the same initial weights for a seed, but not the
same bits: torch.optim.Adam's fused kernel (the autograd backend's optimiser) rounds the Adam
formula differently from `Adam.step`, the hand-written backward divides the Huber gradient by B
where autograd multiplies by 1/B (equal only when B is a power of two), and it writes dL/dW as
one matrix product g^T h where autograd takes (h^T g)^T, which a BLAS may sum in another order.
Measured over 200 updates the two drift apart by about 1e-7 relative (a float32 rounding or
two); tests/test_fastnets.py allows 1e-5.

State is interchangeable: a FlatMLP's state_dict keys are those of nets.MLP (0.weight, 0.bias,
1.weight, ...), and the Adam state of either backend is stored in this module's flat form
(`adam_state_dict`, `load_adam_state_dict`).
"""

from __future__ import annotations

import copy
import math
from typing import Sequence

import torch
from torch import nn

BACKENDS = ("torch", "fast")


def check_backend(backend: str) -> str:
    """`backend` if it is "torch" or "fast"; ValueError otherwise."""
    if backend not in BACKENDS:
        raise ValueError(f"Unknown backend {backend!r}: use 'torch' (autograd, torch.optim.Adam) "
                         f"or 'fast' (explore_kit.learn.fast.flat_nets).")
    return backend


def _views(flat: torch.Tensor, shapes: Sequence[tuple[int, ...]]) -> list[torch.Tensor]:
    """Consecutive views of a 1-D tensor with the given shapes (they share its memory)."""
    views, offset = [], 0
    for shape in shapes:
        size = math.prod(shape)
        views.append(flat[offset:offset + size].view(shape))
        offset += size
    return views


def _linear(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """x W^T + b for one input vector x (n_in,) or a batch (B, n_in): one torch op either way."""
    if x.dim() == 1:
        return torch.addmv(bias, weight, x)
    return torch.addmm(bias, x, weight.t())


_MOVED = ("A FlatMLP's weights are views of one flat float32 CPU tensor, which .to(), .double(), "
          ".cuda() and the like would cut them off from: build the net with backend='torch' to "
          "convert or move it.")


class FlatMLP(nn.ModuleList):
    """A fully connected network, ReLU after every hidden layer, linear output layer, with all
    weights and biases in one flat tensor.

    The layers are ordinary `nn.Linear`s named 0, 1, ..., so `print(net)`, `net(x)` (with
    autograd) and `net.state_dict()` work as usual and the state_dict has the keys of
    `nets.MLP`. Their weights and biases are views into `flat_params`, and `backward` writes
    dLoss/dparams into the matching views of `flat_grads`. `predict` and `activations` run the
    same layers on detached views of the same memory: no autograd graph, no context manager.

    `copy.deepcopy` gives a FlatMLP whose views point into its own new flat tensors (and a
    deep copy of an object holding both a FlatMLP and its `Adam` keeps them linked). `.to()`
    and the like work while they change nothing (float32 on the CPU) and raise a RuntimeError
    otherwise; so does `load_state_dict(..., assign=True)`.

    sizes: layer widths from input to output, e.g. (200, 64, 64, 3). The weights start at zero:
    `FlatMLP.copy_of(layers)` makes one with the weights of another net.
    """

    def __init__(self, sizes: Sequence[int]):
        super().__init__()
        self.sizes = tuple(int(size) for size in sizes)
        if len(self.sizes) < 2 or min(self.sizes) < 1:
            raise ValueError(f"An MLP needs at least two positive layer sizes, got {self.sizes}.")
        n_params = sum(n_out * (n_in + 1) for n_in, n_out in zip(self.sizes, self.sizes[1:]))
        self._bind(torch.zeros(n_params), torch.zeros(n_params))

    def _bind(self, flat_params: torch.Tensor, flat_grads: torch.Tensor) -> None:
        """Make the layers views of `flat_params` and their gradients views of `flat_grads`."""
        shapes = []
        for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:]):
            shapes += [(n_out, n_in), (n_out,)]
        self.flat_params, self.flat_grads = flat_params, flat_grads
        params, grads = _views(flat_params, shapes), _views(flat_grads, shapes)
        self.weight_grads, self.bias_grads = grads[0::2], grads[1::2]
        if len(self) == 0:  # the first call makes the layers
            for weight in params[0::2]:
                self.append(nn.utils.skip_init(nn.Linear, weight.shape[1], weight.shape[0]))
        for layer, weight, bias in zip(self, params[0::2], params[1::2]):
            layer.weight, layer.bias = nn.Parameter(weight), nn.Parameter(bias)
        # The same Parameters in plain lists (nn.Module attribute lookups cost microseconds),
        # and detached views of them, which autograd ignores.
        self.weights = [layer.weight for layer in self]
        self.biases = [layer.bias for layer in self]
        self.weight_data = [weight.detach() for weight in self.weights]
        self.bias_data = [bias.detach() for bias in self.biases]

    def move_to(self, flat_params: torch.Tensor, flat_grads: torch.Tensor) -> None:
        """Copy the weights and gradients into `flat_params` and `flat_grads` (1-D float32
        tensors of the same length, e.g. rows of a `StackedMLP`) and make the layers views of
        them from now on. Everything that holds the layers (a QNetwork, its state_dict) keeps
        working; an `Adam` on the old tensors must be moved too (`StackedAdam` does)."""
        flat_params.copy_(self.flat_params)
        flat_grads.copy_(self.flat_grads)
        self._bind(flat_params, flat_grads)

    @classmethod
    def copy_of(cls, layers: nn.Module) -> FlatMLP:
        """A FlatMLP with the weights of `layers` (an nets.MLP or a FlatMLP), copied."""
        linears = [module for module in layers.modules() if isinstance(module, nn.Linear)]
        net = cls((linears[0].in_features, *(linear.out_features for linear in linears)))
        net.load_state_dict(layers.state_dict())
        return net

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

    # Guards: what would cut the layers off from the flat tensors.

    def __deepcopy__(self, memo: dict) -> FlatMLP:
        new = type(self).__new__(type(self))
        nn.Module.__init__(new)
        memo[id(self)] = new
        new.sizes = self.sizes
        # Through the memo: an Adam copied in the same deepcopy gets these very tensors.
        new._bind(copy.deepcopy(self.flat_params, memo), copy.deepcopy(self.flat_grads, memo))
        new.train(self.training)
        return new

    def _apply(self, fn, recurse: bool = True):
        for tensor in (self.flat_params, self.flat_grads):
            if fn(tensor) is not tensor:
                raise RuntimeError(_MOVED)
        return self

    def _load_from_state_dict(self, state_dict, prefix, local_metadata, strict, missing_keys,
                              unexpected_keys, error_msgs):
        if local_metadata.get("assign_to_params_buffers", False):
            raise RuntimeError("load_state_dict(..., assign=True) would replace a FlatMLP's "
                               "weight views: load without assign (the values are copied).")
        super()._load_from_state_dict(state_dict, prefix, local_metadata, strict, missing_keys,
                                      unexpected_keys, error_msgs)


def td_loss_grad(q: torch.Tensor, target: torch.Tensor, loss: str = "huber") -> torch.Tensor:
    """d td_loss(q, target, loss) / dq, by hand (agent.td_loss is the loss itself).

    "huber": (q - Y) clipped to [-1, 1], over B: DQN's error clipping. "mse": 2 (q - Y) / B.
    q, target: (B,), or (K, B) for K runs at once (a `StackedMLP`'s): B is the last dimension.
    """
    error = q - target
    batch = error.shape[-1]  # B; q and target may also be stacks (K, B) of K runs
    if loss == "huber":
        return error.clamp(-1.0, 1.0).div_(batch)
    return error.mul(2.0 / batch)


# --- Adam -----------------------------------------------------------------------------------------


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
        self.steps += 1
        _adam_update(self.params, self.grads, self.exp_avg, self.exp_avg_sq, self._denominator,
                     self.steps, self.lr, self.betas, self.eps)

    def state_dict(self) -> dict:
        """The step count and both moments (copies)."""
        return {"steps": self.steps, "exp_avg": self.exp_avg.clone(),
                "exp_avg_sq": self.exp_avg_sq.clone()}

    def load_state_dict(self, state: dict, source: str = "the state dict") -> None:
        """Restore `state_dict()`; ValueError naming `source` if it does not fit."""
        check_adam_state(state, self.params.numel(), source)
        self.steps = state["steps"]
        self.exp_avg.copy_(state["exp_avg"])
        self.exp_avg_sq.copy_(state["exp_avg_sq"])


def _adam_update(params, grads, exp_avg, exp_avg_sq, denominator, steps: int, lr: float,
                 betas: tuple[float, float], eps: float) -> None:
    """The t-th Adam step (t = `steps`) in place, elementwise: one row or a stack of rows."""
    beta1, beta2 = betas
    exp_avg.lerp_(grads, 1.0 - beta1)
    exp_avg_sq.mul_(beta2).addcmul_(grads, grads, value=1.0 - beta2)
    bias_correction1 = 1.0 - beta1 ** steps
    bias_correction2 = 1.0 - beta2 ** steps
    torch.sqrt(exp_avg_sq, out=denominator)
    denominator.div_(math.sqrt(bias_correction2)).add_(eps)
    params.addcdiv_(exp_avg, denominator, value=-lr / bias_correction1)


def check_adam_state(state, n_params: int, source: str = "the state dict") -> None:
    """ValueError naming `source` unless `state` is an Adam state in the flat form (keys
    'steps', 'exp_avg', 'exp_avg_sq') for `n_params` parameters."""
    moments = [state.get(key) if isinstance(state, dict) else None
               for key in ("exp_avg", "exp_avg_sq")]
    if not isinstance(state, dict) or not isinstance(state.get("steps"), int) or any(
            not isinstance(m, torch.Tensor) or tuple(m.shape) != (n_params,) for m in moments):
        raise ValueError(
            f"{source} holds no Adam state for {n_params} parameters: expected keys 'steps', "
            f"'exp_avg', 'exp_avg_sq' as written by Adam.state_dict().")


def adam_state_dict(optimizer) -> dict:
    """The state of a fastnets.Adam or a torch.optim.Adam over one net, in the flat form of
    `Adam.state_dict` (the moments of all parameters concatenated in their order), so a
    checkpoint of either backend loads into the other."""
    if isinstance(optimizer, Adam):
        return optimizer.state_dict()
    params = [p for group in optimizer.param_groups for p in group["params"]]
    states = [optimizer.state.get(p, {}) for p in params]
    steps = int(states[0]["step"]) if states and "step" in states[0] else 0

    def flat(key):
        return torch.cat([s[key].detach().reshape(-1) if key in s else torch.zeros(p.numel())
                          for p, s in zip(params, states)])

    return {"steps": steps, "exp_avg": flat("exp_avg"), "exp_avg_sq": flat("exp_avg_sq")}


def load_adam_state_dict(optimizer, state: dict, source: str = "the state dict") -> None:
    """Restore `adam_state_dict(...)` (of either backend) into a fastnets.Adam or a
    torch.optim.Adam; ValueError naming `source` if it does not fit."""
    if isinstance(optimizer, Adam):
        optimizer.load_state_dict(state, source)
        return
    params = [p for group in optimizer.param_groups for p in group["params"]]
    check_adam_state(state, sum(p.numel() for p in params), source)
    if state["steps"] == 0:  # torch.optim.Adam starts from an empty state
        optimizer.state.clear()
        return
    moments = [_views(state[key].detach(), [p.shape for p in params])
               for key in ("exp_avg", "exp_avg_sq")]
    for p, exp_avg, exp_avg_sq in zip(params, *moments):
        optimizer.state[p] = {"step": torch.tensor(float(state["steps"])),
                              "exp_avg": exp_avg.clone(), "exp_avg_sq": exp_avg_sq.clone()}


# --- stacks: K nets of one shape, one batched op for all --------------------------------------


def _rows(n_rows: int, length: int) -> torch.Tensor:
    """A zero (n_rows, length) float32 tensor whose rows start 64 bytes apart or a multiple of
    that, as a lone tensor of its own would (torch aligns its allocations to 64 bytes)."""
    padded = -(-length // 16) * 16  # 16 floats = 64 bytes
    return torch.zeros(n_rows, padded)[:, :length]


class StackedMLP:
    """K FlatMLPs of the same sizes run as one: their `flat_params` and `flat_grads` become
    the rows of two (K, P) tensors, and every layer is one batched op for all K nets.

    The forward pass is `torch.baddbmm` (K matrix products x_k W_k^T + b_k in one call), the
    hand-written backward `torch.bmm` and `torch.sum` over the batch dimension. On this
    machine (one torch thread, denormals flushed) each row of these ops gives exactly the bits
    the net's own `activations` and `backward` give (`tests/test_population.py`); the one
    shape that does not is a single input through a 64 -> 3 layer (torch's small-matrix
    kernel), which acting therefore does per net.

    Each FlatMLP keeps working alone (predict, state_dict, load_state_dict, torch.save): its
    layers are now views of its row (`FlatMLP.move_to`). Inputs are stacks (K, B, n_in).
    """

    def __init__(self, nets: Sequence[FlatMLP]):
        if not nets or len({net.sizes for net in nets}) != 1:
            raise ValueError(f"A StackedMLP needs one or more nets of the same sizes, got "
                             f"{[net.sizes for net in nets]}.")
        self.nets, self.sizes = list(nets), nets[0].sizes
        self.flat_params = _rows(len(nets), nets[0].flat_params.numel())
        self.flat_grads = _rows(len(nets), nets[0].flat_params.numel())
        for row, net in enumerate(self.nets):
            net.move_to(self.flat_params[row], self.flat_grads[row])
        self.weights, self.biases, self.weight_grads, self.bias_grads = [], [], [], []
        offset, k = 0, len(nets)
        for n_in, n_out in zip(self.sizes[:-1], self.sizes[1:]):
            weight, bias = slice(offset, offset + n_out * n_in), slice(offset + n_out * n_in,
                                                                      offset + n_out * (n_in + 1))
            self.weights.append(self.flat_params[:, weight].view(k, n_out, n_in))
            self.biases.append(self.flat_params[:, bias].view(k, 1, n_out))
            self.weight_grads.append(self.flat_grads[:, weight].view(k, n_out, n_in))
            self.bias_grads.append(self.flat_grads[:, bias])
            offset += n_out * (n_in + 1)

    def __len__(self) -> int:
        return len(self.nets)

    def activations(self, x: torch.Tensor) -> list[torch.Tensor]:
        """[x, h_1, ..., h_L] for inputs x (K, B, n_in): FlatMLP.activations of every net."""
        outputs = [x]
        last = len(self.weights) - 1
        for index, (weight, bias) in enumerate(zip(self.weights, self.biases)):
            x = torch.baddbmm(bias, x, weight.transpose(1, 2))
            if index < last:
                x = torch.relu(x)
            outputs.append(x)
        return outputs

    def predict(self, x: torch.Tensor) -> torch.Tensor:
        """The outputs (K, B, n_out) of all K nets for inputs x (K, B, n_in)."""
        return self.activations(x)[-1]

    def backward(self, activations: list[torch.Tensor], grad_output: torch.Tensor) -> None:
        """FlatMLP.backward of every net at once: dL/dW and dL/db into `flat_grads`.

        activations: `self.activations(x)`; grad_output: dL/dy of each net's own loss,
        (K, B, n_out). Per layer: dL/dW = (dL/dy)^T h, dL/db = sum over B of dL/dy,
        dL/dh = (dL/dy) W, dL/dz = dL/dh * ReLU'(z).
        """
        grad = grad_output
        for index in reversed(range(len(self.weights))):
            layer_input = activations[index]
            torch.bmm(grad.transpose(1, 2), layer_input, out=self.weight_grads[index])
            torch.sum(grad, dim=1, out=self.bias_grads[index])
            if index > 0:
                grad = torch.bmm(grad, self.weights[index])
                grad.mul_(layer_input.sign())


class StackedAdam:
    """The `Adam`s of a StackedMLP's nets as one: their moments become rows of (K, P) tensors
    and a step is the seven ops of `Adam.step` on the whole stack.

    That needs one step count, learning rate, betas and eps for all K; when they differ (runs
    resumed from different points, arms with other learning rates) `step` steps each Adam on
    its own row instead, with the same result. Each Adam keeps working alone (its params,
    grads and moments are views of its rows; state_dict, load_state_dict).
    """

    def __init__(self, optimizers: Sequence[Adam], stack: StackedMLP):
        if len(optimizers) != len(stack):
            raise ValueError(f"A StackedAdam needs one Adam per net: {len(optimizers)} for "
                             f"{len(stack)} nets.")
        self.optimizers = list(optimizers)
        self.params, self.grads = stack.flat_params, stack.flat_grads
        shape = self.params.shape
        self.exp_avg, self.exp_avg_sq, self._denominator = (_rows(*shape) for _ in range(3))
        for row, optimizer in enumerate(self.optimizers):
            self.exp_avg[row].copy_(optimizer.exp_avg)
            self.exp_avg_sq[row].copy_(optimizer.exp_avg_sq)
            optimizer.params, optimizer.grads = self.params[row], self.grads[row]
            optimizer.exp_avg, optimizer.exp_avg_sq = self.exp_avg[row], self.exp_avg_sq[row]
            optimizer._denominator = self._denominator[row]

    def step(self) -> None:
        """One Adam step of every net with the gradients now in the stack's `grads`."""
        settings = {(o.steps, o.lr, o.betas, o.eps) for o in self.optimizers}
        if len(settings) > 1:
            for optimizer in self.optimizers:
                optimizer.step()
            return
        for optimizer in self.optimizers:
            optimizer.steps += 1
        first = self.optimizers[0]
        _adam_update(self.params, self.grads, self.exp_avg, self.exp_avg_sq, self._denominator,
                     first.steps, first.lr, first.betas, first.eps)
