"""ICM (explore_kit.learn.icm): Pathak et al.'s encoder, inverse and forward model, their loss weights."""

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from explore_kit.learn.replay import Batch
from explore_kit.config import CuriosityConfig
from explore_kit.learn.curiosity import make_curiosity
from explore_kit.learn.icm import BETA, ICM, LAMBDA
from explore_kit.learn.rnd import RND


def transitions(rng, n=64):
    """Scans whose next scan depends on the action: the inverse model can learn it."""
    obs = rng.random((n, 200), dtype=np.float32)
    action = rng.integers(0, 3, n)
    next_obs = obs.copy()
    for i, a in enumerate(action):
        next_obs[i] = np.roll(obs[i], 10 * (int(a) - 1))
    return Batch(torch.from_numpy(obs), torch.from_numpy(action), torch.zeros(n),
                 torch.from_numpy(next_obs), torch.zeros(n))


def test_the_loss_weights_are_pathak_et_al_2017():
    assert (BETA, LAMBDA) == (0.2, 0.1)
    assert CuriosityConfig().icm_beta == BETA
    assert ICM(CuriosityConfig()).beta == 0.2


def test_update_is_one_adam_step_on_08_inverse_plus_02_forward_loss():
    icm = ICM(CuriosityConfig(), seed=0)
    b = transitions(np.random.default_rng(0))
    # By hand, from the nets as they are before the step.
    phi, phi_next = icm.encoder(b.obs), icm.encoder(b.next_obs)
    logits = icm.inverse(torch.cat((phi, phi_next), 1))
    pred = icm.forward(torch.cat((phi, F.one_hot(b.action, 3).float()), 1))
    expected = 0.8 * F.cross_entropy(logits, b.action) + 0.2 * (0.5 * (pred - phi_next).square().sum(1)).mean()
    reward = icm.intrinsic_rewards(b.obs, b.action, b.next_obs)
    torch.testing.assert_close(reward, (0.5 * (pred - phi_next).square().sum(1)).detach())
    before = [p.detach().clone() for p in icm.nets.parameters()]
    assert icm.update(b) == pytest.approx(expected.item(), rel=1e-5)
    assert all(not torch.equal(a, p) for a, p in zip(before, icm.nets.parameters()))


def test_the_inverse_model_learns_the_action_and_rewards_fade_on_replayed_transitions():
    icm = ICM(CuriosityConfig(), seed=1)
    b = transitions(np.random.default_rng(1), n=128)
    start = icm.intrinsic_rewards(b.obs, b.action, b.next_obs).mean()
    for _ in range(300):
        icm.update(b)
    with torch.no_grad():
        phi, phi_next = icm.encoder(b.obs), icm.encoder(b.next_obs)
        guess = icm.inverse(torch.cat((phi, phi_next), 1)).argmax(1)
    assert (guess == b.action).float().mean() > 0.9  # chance is 1/3
    assert icm.intrinsic_rewards(b.obs, b.action, b.next_obs).mean() < start


def test_one_reward_equals_the_batch_reward_state_round_trip_and_rng_untouched(tmp_path):
    state = torch.get_rng_state()
    icm = ICM(CuriosityConfig(), seed=2)
    assert torch.equal(torch.get_rng_state(), state)
    b = transitions(np.random.default_rng(2), n=4)
    many = icm.intrinsic_rewards(b.obs, b.action, b.next_obs)
    assert icm.intrinsic_reward(b.obs[1].numpy(), int(b.action[1]), b.next_obs[1].numpy()) == \
        pytest.approx(float(many[1]), rel=1e-6)
    icm.update(transitions(np.random.default_rng(3)))
    icm.save(tmp_path / "icm.pt")
    other = ICM(CuriosityConfig(), seed=50)
    other.load(tmp_path / "icm.pt")
    batch = transitions(np.random.default_rng(4))
    assert icm.update(batch) == other.update(batch)
    assert isinstance(make_curiosity(CuriosityConfig(module="icm")), ICM)


def test_a_checkpoint_of_another_module_or_size_is_one_sentence():
    icm = ICM(CuriosityConfig())
    with pytest.raises(ValueError, match=r"holds the state of the 'rnd' curiosity module, not of 'icm'"):
        icm.load_state_dict(RND(CuriosityConfig()).state_dict(), "The checkpoint's curiosity")
    with pytest.raises(ValueError, match=r"holds no ICM of these layer sizes"):
        icm.load_state_dict(ICM(CuriosityConfig(feature_size=32)).state_dict(), "The checkpoint's curiosity")
