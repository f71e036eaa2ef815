"""Curiosity: Eq. 9, the forward model, its training and the intrinsic reward it pays."""

import numpy as np
import pytest
import torch
from torch.nn.utils import parameters_to_vector

from explore_kit.learn.nets import MLP
from explore_kit.learn.replay import Batch
from explore_kit.config import CuriosityConfig
from explore_kit.learn.curiosity import Curiosity, ForwardModel, action_feature, prediction_error
from explore_kit.learn.fast.flat_nets import FlatMLP

BACKENDS = ["torch", "fast"]


def weights(net) -> torch.Tensor:
    """All weights of a net in one vector (a copy)."""
    return parameters_to_vector(net.parameters()).detach().clone()


def test_prediction_error_mse_and_signed_by_hand():
    pred = torch.tensor([[1.0, 3.0], [0.5, 0.5]])
    target = torch.tensor([[2.0, 2.0], [0.0, 0.0]])
    # Row 0: errors -1 and +1: squared mean 1, signed mean 0 (they cancel).
    torch.testing.assert_close(prediction_error(pred, target, "mse"), torch.tensor([1.0, 0.25]))
    torch.testing.assert_close(prediction_error(pred, target, "signed"), torch.tensor([0.0, 0.5]))
    assert prediction_error(pred, target).shape == (2,)  # "mse" is the default
    with pytest.raises(ValueError, match="signed"):
        prediction_error(pred, target, "abs")


def test_action_feature_scales_the_index_to_unit_range():
    torch.testing.assert_close(action_feature(torch.tensor([0, 1, 2])),
                               torch.tensor([[0.0], [0.5], [1.0]]))
    assert action_feature(2).shape == (1,)


@pytest.mark.parametrize("backend", BACKENDS)
def test_forward_model_is_201_64_64_200(backend):
    model = ForwardModel(generator=torch.Generator(), backend=backend)
    assert model.sizes == (201, 64, 64, 200)
    assert isinstance(model.layers, MLP if backend == "torch" else FlatMLP)
    assert model(torch.rand(5, 200), torch.tensor([0, 1, 2, 0, 1])).shape == (5, 200)
    assert model(np.zeros(200, dtype=np.float32), 1).shape == (200,)
    obs, action = torch.rand(5, 200), torch.tensor([0, 1, 2, 0, 1])
    pred = model.predict(model.inputs(obs, action))
    assert torch.equal(pred, model(obs, action).detach()) and not pred.requires_grad


def test_the_default_backend_is_fast_and_others_are_refused():
    assert Curiosity(CuriosityConfig(), seed=0).backend == "fast"
    assert isinstance(Curiosity(CuriosityConfig(), seed=0).model.layers, FlatMLP)
    torch_curiosity = Curiosity(CuriosityConfig(), seed=0, backend="torch")
    assert isinstance(torch_curiosity.model.layers, torch.nn.Sequential)
    assert isinstance(torch_curiosity.optimizer, torch.optim.Adam)
    with pytest.raises(ValueError, match="'torch'.*'fast'"):
        Curiosity(CuriosityConfig(), seed=0, backend="jax")


def test_torch_update_is_one_adam_step_on_the_mse():
    curiosity = Curiosity(CuriosityConfig(), seed=0, backend="torch")
    model = ForwardModel(generator=torch.Generator())
    model.load_state_dict(curiosity.model.state_dict())
    optimizer = torch.optim.Adam(model.parameters(), lr=0.002, foreach=False)
    rng = np.random.default_rng(0)
    for _ in range(10):
        batch = Batch(torch.from_numpy(rng.random((64, 200), dtype=np.float32)),
                      torch.from_numpy(rng.integers(0, 3, 64)), torch.zeros(64),
                      torch.from_numpy(rng.random((64, 200), dtype=np.float32)), torch.zeros(64))
        ours = curiosity.update(batch)
        reference = ((model(batch.obs, batch.action) - batch.next_obs) ** 2).mean()
        optimizer.zero_grad()
        reference.backward()
        optimizer.step()
        assert ours == pytest.approx(reference.item(), rel=1e-5)
    torch.testing.assert_close(weights(curiosity.model), weights(model), rtol=1e-5, atol=1e-6)


def scan_pair(rng):
    """A scan and a next scan, ranges in [0, 1]."""
    return rng.random(200, dtype=np.float32), rng.random(200, dtype=np.float32)


def repeated_batch(obs, action, next_obs, batch_size=32) -> Batch:
    """A replay batch holding one transition `batch_size` times."""
    def rows(x):
        return torch.from_numpy(np.repeat(np.asarray(x)[None], batch_size, axis=0))

    return Batch(rows(obs), torch.full((batch_size,), action), torch.zeros(batch_size),
                 rows(next_obs), torch.zeros(batch_size))


@pytest.mark.parametrize("backend", BACKENDS)
def test_intrinsic_reward_falls_on_a_familiar_transition_and_stays_high_on_a_new_one(backend):
    rng = np.random.default_rng(0)
    seen_obs, seen_next = scan_pair(rng)
    new_obs, new_next = scan_pair(rng)
    curiosity = Curiosity(CuriosityConfig(), seed=0, backend=backend)
    before = curiosity.intrinsic_reward(seen_obs, 0, seen_next)
    batch = repeated_batch(seen_obs, 0, seen_next)
    losses = [curiosity.update(batch) for _ in range(200)]
    after = curiosity.intrinsic_reward(seen_obs, 0, seen_next)
    assert after < 0.05 * before
    assert losses[-1] == pytest.approx(after, rel=0.2)  # the training loss is the same error
    assert curiosity.intrinsic_reward(new_obs, 2, new_next) > 10 * after


@pytest.mark.parametrize("backend", BACKENDS)
def test_update_lowers_the_loss_on_replay_batches(backend):
    rng = np.random.default_rng(1)
    obs = torch.from_numpy(rng.random((256, 200), dtype=np.float32))
    action = torch.from_numpy(rng.integers(0, 3, 256))
    next_obs = torch.roll(obs, shifts=1, dims=1)  # a learnable rule: the scan rotates one beam
    curiosity = Curiosity(CuriosityConfig(), seed=0, backend=backend)
    losses = []
    for step in range(150):
        index = torch.from_numpy(rng.integers(0, 256, 64))
        batch = Batch(obs[index], action[index], torch.zeros(64), next_obs[index], torch.zeros(64))
        losses.append(curiosity.update(batch))
    assert np.mean(losses[-10:]) < 0.5 * np.mean(losses[:10])


@pytest.mark.parametrize("backend", BACKENDS)
def test_signed_error_config_gives_the_signed_reward(backend):
    rng = np.random.default_rng(2)
    obs, next_obs = scan_pair(rng)
    mse = Curiosity(CuriosityConfig(error="mse"), seed=0, backend=backend)
    signed = Curiosity(CuriosityConfig(error="signed"), seed=0, backend=backend)
    pred = mse.model(obs, 1).detach()
    assert mse.intrinsic_reward(obs, 1, next_obs) == pytest.approx(
        float(((pred - torch.from_numpy(next_obs)) ** 2).mean()))
    assert signed.intrinsic_reward(obs, 1, next_obs) == pytest.approx(
        float((pred - torch.from_numpy(next_obs)).mean()))
    with pytest.raises(ValueError, match="signed"):
        Curiosity(CuriosityConfig(error="abs"))


@pytest.mark.parametrize("backend", BACKENDS)
def test_same_seed_same_model_and_losses(backend):
    rng = np.random.default_rng(3)
    obs, next_obs = scan_pair(rng)
    batch = repeated_batch(obs, 1, next_obs)
    a, b, c = (Curiosity(CuriosityConfig(), seed=s, backend=backend) for s in (4, 4, 5))
    assert torch.equal(weights(a.model), weights(b.model))
    assert not torch.equal(weights(a.model), weights(c.model))
    assert [a.update(batch) for _ in range(3)] == [b.update(batch) for _ in range(3)]


@pytest.mark.parametrize("saved_with", BACKENDS)
@pytest.mark.parametrize("loaded_with", BACKENDS)
def test_state_dict_roundtrip_and_mismatch(tmp_path, saved_with, loaded_with):
    rng = np.random.default_rng(4)
    obs, next_obs = scan_pair(rng)
    curiosity = Curiosity(CuriosityConfig(), seed=0, backend=saved_with)
    curiosity.update(repeated_batch(obs, 0, next_obs))
    path = tmp_path / "forward.pt"
    curiosity.save(path)
    restored = Curiosity(CuriosityConfig(), seed=1, backend=loaded_with)
    restored.load(path)
    reward = curiosity.intrinsic_reward(obs, 0, next_obs)
    assert restored.intrinsic_reward(obs, 0, next_obs) == reward
    batch = repeated_batch(obs, 2, next_obs)
    if saved_with == loaded_with:
        assert restored.update(batch) == curiosity.update(batch)
    else:  # the same numbers, not necessarily the same bits (test_fastnets.py)
        assert restored.update(batch) == pytest.approx(curiosity.update(batch), rel=1e-5)
    torch.testing.assert_close(weights(restored.model), weights(curiosity.model),
                               rtol=1e-5, atol=1e-6)
    with pytest.raises(ValueError, match="forward.pt"):
        Curiosity(CuriosityConfig(hidden_sizes=(32,)), seed=0, backend=loaded_with).load(path)
    state = torch.load(path, weights_only=True)
    state["optimizer"]["exp_avg"] = state["optimizer"]["exp_avg"][:10]
    with pytest.raises(ValueError, match=r"\['optimizer'\]"):
        Curiosity(CuriosityConfig(), seed=0, backend=loaded_with).load_state_dict(state)
