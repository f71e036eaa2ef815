"""Curiosity: Eq. 9, the forward model, its training and the intrinsic reward it pays."""

import numpy as np
import pytest
import torch

from explore_kit.agent import Batch
from explore_kit.config import CuriosityConfig
from explore_kit.curiosity import Curiosity, ForwardModel, action_feature, prediction_error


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


def test_forward_model_is_201_64_64_200():
    model = ForwardModel(generator=torch.Generator())
    assert model.sizes == (201, 64, 64, 200)
    assert model(torch.rand(5, 200), torch.tensor([0, 1, 2, 0, 1])).shape == (5, 200)
    assert model(np.zeros(200, dtype=np.float32), 1).shape == (200,)


def test_forward_model_backward_matches_autograd():
    model = ForwardModel(generator=torch.Generator().manual_seed(0))
    obs, action = torch.rand(16, 200), torch.arange(16) % 3
    grad_output = torch.randn(16, 200, generator=torch.Generator().manual_seed(1))
    model.backward(model.activations(model.inputs(obs, action)), grad_output)
    (model(obs, action) * grad_output).sum().backward()  # autograd, dL/dpred = grad_output
    for layer, weight_grad, bias_grad in zip(model.layers, model.weight_grads, model.bias_grads):
        torch.testing.assert_close(weight_grad, layer.weight.grad, rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(bias_grad, layer.bias.grad, rtol=1e-5, atol=1e-5)


def test_update_equals_autograd_with_torch_adam():
    curiosity = Curiosity(CuriosityConfig(), seed=0)
    model = ForwardModel(generator=torch.Generator())
    model.load_state_dict(curiosity.model.state_dict())
    optimizer = torch.optim.Adam(model.parameters(), lr=0.002, foreach=False)
    rng = np.random.default_rng(0)
    for _ in range(10):
        batch = Batch(torch.from_numpy(rng.random((64, 200), dtype=np.float32)),
                      torch.from_numpy(rng.integers(0, 3, 64)), torch.zeros(64),
                      torch.from_numpy(rng.random((64, 200), dtype=np.float32)), torch.zeros(64))
        ours = curiosity.update(batch)
        reference = torch.nn.functional.mse_loss(model(batch.obs, batch.action), batch.next_obs)
        optimizer.zero_grad()
        reference.backward()
        optimizer.step()
        assert ours == pytest.approx(reference.item(), rel=1e-5)
    torch.testing.assert_close(curiosity.model.flat_params, model.flat_params, rtol=1e-5, atol=1e-6)


def scan_pair(rng):
    """A scan and a next scan, ranges in [0, 1]."""
    return rng.random(200, dtype=np.float32), rng.random(200, dtype=np.float32)


def repeated_batch(obs, action, next_obs, batch_size=32) -> Batch:
    """A replay batch holding one transition `batch_size` times."""
    def rows(x):
        return torch.from_numpy(np.repeat(np.asarray(x)[None], batch_size, axis=0))

    return Batch(rows(obs), torch.full((batch_size,), action), torch.zeros(batch_size),
                 rows(next_obs), torch.zeros(batch_size))


def test_intrinsic_reward_falls_on_a_familiar_transition_and_stays_high_on_a_new_one():
    rng = np.random.default_rng(0)
    seen_obs, seen_next = scan_pair(rng)
    new_obs, new_next = scan_pair(rng)
    curiosity = Curiosity(CuriosityConfig(), seed=0)
    before = curiosity.intrinsic_reward(seen_obs, 0, seen_next)
    batch = repeated_batch(seen_obs, 0, seen_next)
    losses = [curiosity.update(batch) for _ in range(200)]
    after = curiosity.intrinsic_reward(seen_obs, 0, seen_next)
    assert after < 0.05 * before
    assert losses[-1] == pytest.approx(after, rel=0.2)  # the training loss is the same error
    assert curiosity.intrinsic_reward(new_obs, 2, new_next) > 10 * after


def test_update_lowers_the_loss_on_replay_batches():
    rng = np.random.default_rng(1)
    obs = torch.from_numpy(rng.random((256, 200), dtype=np.float32))
    action = torch.from_numpy(rng.integers(0, 3, 256))
    next_obs = torch.roll(obs, shifts=1, dims=1)  # a learnable rule: the scan rotates one beam
    curiosity = Curiosity(CuriosityConfig(), seed=0)
    losses = []
    for step in range(150):
        index = torch.from_numpy(rng.integers(0, 256, 64))
        batch = Batch(obs[index], action[index], torch.zeros(64), next_obs[index], torch.zeros(64))
        losses.append(curiosity.update(batch))
    assert np.mean(losses[-10:]) < 0.5 * np.mean(losses[:10])


def test_signed_error_config_gives_the_signed_reward():
    rng = np.random.default_rng(2)
    obs, next_obs = scan_pair(rng)
    mse = Curiosity(CuriosityConfig(error="mse"), seed=0)
    signed = Curiosity(CuriosityConfig(error="signed"), seed=0)
    pred = mse.model(obs, 1).detach()
    assert mse.intrinsic_reward(obs, 1, next_obs) == pytest.approx(
        float(((pred - torch.from_numpy(next_obs)) ** 2).mean()))
    assert signed.intrinsic_reward(obs, 1, next_obs) == pytest.approx(
        float((pred - torch.from_numpy(next_obs)).mean()))
    with pytest.raises(ValueError, match="signed"):
        Curiosity(CuriosityConfig(error="abs"))


def test_same_seed_same_model_and_losses():
    rng = np.random.default_rng(3)
    obs, next_obs = scan_pair(rng)
    batch = repeated_batch(obs, 1, next_obs)
    a, b, c = (Curiosity(CuriosityConfig(), seed=s) for s in (4, 4, 5))
    assert torch.equal(a.model.flat_params, b.model.flat_params)
    assert not torch.equal(a.model.flat_params, c.model.flat_params)
    assert [a.update(batch) for _ in range(3)] == [b.update(batch) for _ in range(3)]


def test_state_dict_roundtrip_and_mismatch(tmp_path):
    rng = np.random.default_rng(4)
    obs, next_obs = scan_pair(rng)
    curiosity = Curiosity(CuriosityConfig(), seed=0)
    curiosity.update(repeated_batch(obs, 0, next_obs))
    path = tmp_path / "forward.pt"
    curiosity.save(path)
    restored = Curiosity(CuriosityConfig(), seed=1)
    restored.load(path)
    reward = curiosity.intrinsic_reward(obs, 0, next_obs)
    assert restored.intrinsic_reward(obs, 0, next_obs) == reward
    batch = repeated_batch(obs, 2, next_obs)
    assert restored.update(batch) == curiosity.update(batch)
    with pytest.raises(ValueError, match="forward.pt"):
        Curiosity(CuriosityConfig(hidden_sizes=(32,)), seed=0).load(path)
