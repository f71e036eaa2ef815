"""The fast backend: the hand-written backward pass, the flat Adam, the guards against deepcopy
and .to(), and its agreement with the autograd backend, step for step.

Tolerance of the agreement: 1e-5 relative (1e-6 absolute on weights of size ~0.1). Both
backends compute the same formulas from the same initial weights; they differ only by float32
rounding (eps 1.2e-7): torch.optim.Adam's fused kernel rounds the Adam formula differently,
the hand-written backward divides the Huber gradient by B where autograd multiplies by 1/B,
and it writes dL/dW as g^T h where autograd takes (h^T g)^T. Adam's steps are normalised
(lr m / sqrt(v)), so such roundings do not grow fast: measured over 200 updates they stay near
1e-7 relative. 1e-5 leaves a margin of about 100 for other BLAS builds and torch versions, and
is still far below what a real bug moves (a learning rate 1 % off, a gradient 0.1 % off or
another Adam eps fail it within a few updates; test_a_wrong_step_breaks_the_agreement).
"""

import copy

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch.nn.utils import parameters_to_vector

from explore_kit.learn.agent import DDQNAgent, td_loss
from explore_kit.learn.nets import MLP, QNetwork
from explore_kit.learn.replay import Batch
from explore_kit.config import AgentConfig, CuriosityConfig
from explore_kit.learn.curiosity import Curiosity, ForwardModel
from explore_kit.learn.fast.flat_nets import (
    Adam, FlatMLP, adam_state_dict, check_backend, load_adam_state_dict, td_loss_grad,
)

RTOL, ATOL = 1e-5, 1e-6


def weights(net) -> torch.Tensor:
    return parameters_to_vector(net.parameters()).detach().clone()


def batches(seed, n, batch_size=50):
    """Replay-like batches (batch size 50: not a power of two, so the Huber gradients round
    differently too); rewards 0 or -100, done on the -100 rows."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        done = (rng.random(batch_size) < 0.25).astype(np.float32)
        out.append(Batch(torch.from_numpy(rng.random((batch_size, 200), dtype=np.float32)),
                         torch.from_numpy(rng.integers(0, 3, batch_size)),
                         torch.from_numpy(-100.0 * done),
                         torch.from_numpy(rng.random((batch_size, 200), dtype=np.float32)),
                         torch.from_numpy(done)))
    return out


# --- the pieces ----------------------------------------------------------------------------------


@pytest.mark.parametrize("sizes", [(200, 64, 64, 3), (201, 64, 64, 200), (5, 2)])
def test_hand_written_backward_matches_autograd(sizes):
    net = FlatMLP.copy_of(MLP(sizes, torch.Generator().manual_seed(0)))
    x = torch.rand(32, sizes[0], generator=torch.Generator().manual_seed(1))
    grad_output = torch.randn(32, sizes[-1], generator=torch.Generator().manual_seed(2))
    net.backward(net.activations(x), grad_output)
    (net(x) * grad_output).sum().backward()  # dL/dy = grad_output
    for layer, weight_grad, bias_grad in zip(net, net.weight_grads, net.bias_grads):
        torch.testing.assert_close(weight_grad, layer.weight.grad, rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(bias_grad, layer.bias.grad, rtol=1e-5, atol=1e-5)
    assert net.flat_grads.abs().sum() > 0


@pytest.mark.parametrize("loss", ["huber", "mse"])
def test_td_loss_grad_matches_autograd(loss):
    q = torch.tensor([0.2, -3.0, 5.0, 0.9], requires_grad=True)
    target = torch.tensor([0.0, 0.0, 1.0, 0.0])
    td_loss(q, target, loss).backward()
    grad = td_loss_grad(q.detach(), target, loss)
    torch.testing.assert_close(grad, q.grad)
    if loss == "huber":  # error clipping: large errors give a gradient of +-1 / B
        assert grad[1] == pytest.approx(-0.25) and grad[2] == pytest.approx(0.25)


@pytest.mark.parametrize("options", [{"foreach": False}, {"foreach": True}])
def test_adam_matches_torch_optim_adam(options):
    gen = torch.Generator().manual_seed(0)
    params = torch.randn(50, generator=gen)
    grads = torch.zeros(50)
    reference = torch.nn.Parameter(params.clone())
    ours = Adam(params, grads, lr=0.002)
    theirs = torch.optim.Adam([reference], lr=0.002, **options)
    start = params.clone()
    for _ in range(5):
        grads.copy_(torch.randn(50, generator=gen))
        reference.grad = grads.clone()
        ours.step()
        theirs.step()
    torch.testing.assert_close(params, reference.detach(), rtol=0, atol=1e-7)
    assert not torch.equal(params, start)


def test_adam_state_converts_between_the_backends():
    """torch.optim.Adam's state goes to the flat form and back, and a fastnets.Adam loaded with
    it takes the same next step."""
    gen = torch.Generator().manual_seed(0)
    net = MLP((4, 3, 2), gen)
    optimizer = torch.optim.Adam(net.parameters(), lr=0.01)
    assert adam_state_dict(optimizer)["steps"] == 0  # before the first step: zeros
    for _ in range(3):
        net(torch.rand(8, 4, generator=gen)).square().sum().backward()
        optimizer.step()
    state = adam_state_dict(optimizer)
    assert state["steps"] == 3 and state["exp_avg"].shape == (4 * 3 + 3 + 3 * 2 + 2,)
    assert torch.equal(state["exp_avg"][:12], optimizer.state[net[0].weight]["exp_avg"].reshape(-1))

    flat = FlatMLP.copy_of(net)
    fast = Adam(flat.flat_params, flat.flat_grads, lr=0.01)
    load_adam_state_dict(fast, state)
    other = torch.optim.Adam(MLP((4, 3, 2)).parameters(), lr=0.01)
    load_adam_state_dict(other, state)
    assert all(torch.equal(a, b) for a, b in zip(adam_state_dict(other).values(), state.values())
               if isinstance(a, torch.Tensor))
    x = torch.rand(8, 4, generator=gen)
    optimizer.zero_grad()
    net(x).square().sum().backward()
    optimizer.step()
    activations = flat.activations(x)
    flat.backward(activations, 2 * activations[-1])
    fast.step()
    torch.testing.assert_close(flat.flat_params, weights(net), rtol=RTOL, atol=1e-7)
    with pytest.raises(ValueError, match="no Adam state for 23 parameters"):
        load_adam_state_dict(other, {"steps": 1, "exp_avg": torch.zeros(5),
                                     "exp_avg_sq": torch.zeros(5)})


def test_unknown_backends_are_refused():
    assert check_backend("fast") == "fast" and check_backend("torch") == "torch"
    for bad in ("Torch", "numpy", ""):
        with pytest.raises(ValueError, match="Unknown backend"):
            check_backend(bad)
    with pytest.raises(ValueError, match="Unknown backend"):
        QNetwork(backend="cuda")


# --- same start, same numbers --------------------------------------------------------------------


def test_initial_weights_are_the_same_for_both_backends():
    for seed in (0, 7):
        nets = [QNetwork(generator=torch.Generator().manual_seed(seed), backend=b)
                for b in ("torch", "fast")]
        assert torch.equal(weights(nets[0]), weights(nets[1]))
        assert nets[0].state_dict().keys() == nets[1].state_dict().keys()
        agents = [DDQNAgent(AgentConfig(backend=b), seed=seed) for b in ("torch", "fast")]
        assert torch.equal(weights(agents[0].online), weights(agents[1].online))
        assert torch.equal(weights(agents[0].target), weights(agents[1].target))
        models = [Curiosity(CuriosityConfig(), seed=seed, backend=b).model for b in ("torch", "fast")]
        assert torch.equal(weights(models[0]), weights(models[1]))
    assert list(nets[0].state_dict()) == ["layers.0.weight", "layers.0.bias", "layers.1.weight",
                                          "layers.1.bias", "layers.2.weight", "layers.2.bias"]


@pytest.mark.parametrize("loss", ["huber", "mse"])
def test_200_agent_updates_agree_between_the_backends(loss):
    fast = DDQNAgent(AgentConfig(loss=loss, backend="fast"), seed=0)
    slow = DDQNAgent(AgentConfig(loss=loss, backend="torch"), seed=0)
    probe = batches(99, 1)[0].obs
    for step, batch in enumerate(batches(0, 200), start=1):
        assert fast.update(batch) == pytest.approx(slow.update(batch), rel=RTOL)
        torch.testing.assert_close(fast.online.predict(probe), slow.online.predict(probe),
                                   rtol=RTOL, atol=ATOL)
        if step % 50 == 0:  # a target sync now and then, as every 7 episodes in training
            fast.sync_target()
            slow.sync_target()
    torch.testing.assert_close(weights(fast.online), weights(slow.online), rtol=RTOL, atol=ATOL)
    torch.testing.assert_close(weights(fast.target), weights(slow.target), rtol=RTOL, atol=ATOL)
    for key, value in fast.state_dict()["optimizer"].items():
        other = slow.state_dict()["optimizer"][key]
        if isinstance(value, torch.Tensor):  # moments: relative to their largest element
            torch.testing.assert_close(value, other, rtol=0, atol=RTOL * float(other.abs().max()))
        else:
            assert value == other == 200


def test_200_curiosity_updates_agree_between_the_backends():
    fast = Curiosity(CuriosityConfig(), seed=0, backend="fast")
    slow = Curiosity(CuriosityConfig(), seed=0, backend="torch")
    rng = np.random.default_rng(5)
    for batch in batches(1, 200):
        assert fast.update(batch) == pytest.approx(slow.update(batch), rel=RTOL)
        obs, next_obs = rng.random(200, dtype=np.float32), rng.random(200, dtype=np.float32)
        action = int(rng.integers(3))
        assert fast.intrinsic_reward(obs, action, next_obs) == pytest.approx(
            slow.intrinsic_reward(obs, action, next_obs), rel=RTOL)
    torch.testing.assert_close(weights(fast.model), weights(slow.model), rtol=RTOL, atol=ATOL)


def test_a_wrong_step_breaks_the_agreement():
    """The tolerance is tight enough to see a real difference: a learning rate 1 % off."""
    fast = DDQNAgent(AgentConfig(backend="fast"), seed=0)
    slow = DDQNAgent(AgentConfig(backend="torch", learning_rate=0.00202), seed=0)
    losses = [(fast.update(batch), slow.update(batch)) for batch in batches(0, 20)]
    assert any(a != pytest.approx(b, rel=RTOL) for a, b in losses)


# --- deepcopy, .to(), assign ---------------------------------------------------------------------


def test_deepcopy_of_a_fast_net_keeps_predict_and_forward_together():
    net = QNetwork(generator=torch.Generator().manual_seed(0), backend="fast")
    twin = copy.deepcopy(net)
    x = torch.rand(6, 200, generator=torch.Generator().manual_seed(1))
    assert torch.equal(twin.predict(x), net.predict(x))
    twin.layers.flat_params.mul_(0.5)  # what Adam and sync_target do: write the flat tensor
    assert torch.equal(twin.predict(x), twin(x).detach())  # still the same weights
    assert not torch.equal(twin.predict(x), net.predict(x))  # and not the original's
    with torch.no_grad():
        twin.layers[0].bias.add_(1.0)  # writing a layer writes the flat tensor too
    assert torch.equal(twin.predict(x), twin(x).detach())
    assert twin.layers[0].bias.data_ptr() == twin.layers.bias_data[0].data_ptr()


def test_deepcopy_of_a_fast_agent_gives_an_agent_that_trains_on_its_own():
    agent = DDQNAgent(AgentConfig(backend="fast"), seed=0)
    train = batches(0, 6)
    agent.update(train[0])
    twin = copy.deepcopy(agent)
    before = weights(agent.online)
    x = train[-1].obs
    for batch in train[1:]:  # the copy's Adam moves the copy's flat tensor, not the original's
        assert twin.update(batch) == agent.update(batch)
        assert torch.equal(twin.online.predict(x), twin.online(x).detach())
    assert torch.equal(weights(twin.online), weights(agent.online))
    assert not torch.equal(weights(agent.online), before)
    twin.update(train[0])
    assert not torch.equal(weights(twin.online), weights(agent.online))
    twin.sync_target()
    assert torch.equal(twin.target.predict(x), twin.target(x).detach())
    assert torch.equal(twin.target.predict(x), twin.online.predict(x))


def test_deepcopy_as_the_usual_target_net_works_with_either_backend():
    """The textbook way to make a target net: target = copy.deepcopy(online)."""
    for backend in ("torch", "fast"):
        online = QNetwork(generator=torch.Generator().manual_seed(0), backend=backend)
        target = copy.deepcopy(online)
        x = torch.rand(3, 200)
        with torch.no_grad():
            for p in online.parameters():
                p.add_(0.1)
        assert torch.equal(target.predict(x), target(x).detach())
        assert not torch.equal(target.predict(x), online.predict(x))


def test_to_and_friends_work_when_they_change_nothing_and_raise_otherwise():
    net = QNetwork(generator=torch.Generator().manual_seed(0), backend="fast")
    x = torch.rand(2, 200)
    assert net.to("cpu") is net and net.to(torch.float32) is net and net.float() is net
    assert torch.equal(net.predict(x), net(x).detach())
    for move in (lambda n: n.to(torch.float64), lambda n: n.double(), lambda n: n.half()):
        with pytest.raises(RuntimeError, match="backend='torch'"):
            move(net)
    assert torch.equal(net.predict(x), net(x).detach())  # nothing was cut
    slow = QNetwork(generator=torch.Generator().manual_seed(0), backend="torch").double()
    assert slow(x.double()).dtype == torch.float64  # the autograd backend converts as usual


def test_load_state_dict_with_assign_is_refused_by_a_fast_net():
    net = QNetwork(generator=torch.Generator().manual_seed(0), backend="fast")
    other = QNetwork(generator=torch.Generator().manual_seed(1))
    with pytest.raises(RuntimeError, match="assign=True"):
        net.load_state_dict(other.state_dict(), assign=True)
    state = other.state_dict()  # (torch keeps assign=True in the metadata of the first one)
    net.load_state_dict(state)
    assert torch.equal(weights(net), parameters_to_vector(state.values()))
    assert torch.equal(net.layers.flat_params, weights(net))


def test_forward_model_fast_and_torch_share_the_state_dict():
    fast = ForwardModel(generator=torch.Generator().manual_seed(0), backend="fast")
    slow = ForwardModel(generator=torch.Generator().manual_seed(1), backend="torch")
    slow.load_state_dict(fast.state_dict())
    obs, action = torch.rand(4, 200), torch.tensor([0, 1, 2, 1])
    assert torch.equal(fast(obs, action), slow(obs, action))
    grad = torch.randn(4, 200)
    F.mse_loss(slow(obs, action), obs).backward()
    assert all(p.grad is not None for p in slow.parameters())
