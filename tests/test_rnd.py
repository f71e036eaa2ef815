"""RND (explore_kit.learn.rnd): a fixed random target, a predictor that learns it, Curiosity's interface."""

import numpy as np
import pytest
import torch

from explore_kit.learn.replay import Batch
from explore_kit.config import CuriosityConfig
from explore_kit.learn.curiosity import Curiosity, make_curiosity
from explore_kit.learn.rnd import RND


def batch(rng, n=64, obs_dim=200):
    return Batch(torch.from_numpy(rng.random((n, obs_dim), dtype=np.float32)),
                 torch.from_numpy(rng.integers(0, 3, n)), torch.zeros(n),
                 torch.from_numpy(rng.random((n, obs_dim), dtype=np.float32)), torch.zeros(n))


def test_the_target_stays_fixed_and_the_predictor_learns_the_scans_it_is_shown():
    rnd = RND(CuriosityConfig(), seed=3)
    target = {k: v.clone() for k, v in rnd.target.state_dict().items()}
    rng = np.random.default_rng(0)
    seen, novel = batch(rng), batch(rng)
    before_seen = rnd.intrinsic_rewards(seen.obs, seen.action, seen.next_obs).mean()
    losses = [rnd.update(seen) for _ in range(200)]
    assert losses[-1] < 0.2 * losses[0]
    for key, value in rnd.target.state_dict().items():
        assert torch.equal(value, target[key]), key
    after_seen = rnd.intrinsic_rewards(seen.obs, seen.action, seen.next_obs).mean()
    after_novel = rnd.intrinsic_rewards(novel.obs, novel.action, novel.next_obs).mean()
    assert after_seen < 0.2 * before_seen
    assert after_novel > 2 * after_seen  # what it has not replayed still pays


def test_one_reward_equals_the_batch_reward_and_ignores_obs_and_action():
    rnd = RND(CuriosityConfig(), seed=0)
    rng = np.random.default_rng(1)
    b = batch(rng, n=5)
    many = rnd.intrinsic_rewards(b.obs, b.action, b.next_obs)
    assert many.shape == (5,)
    for i in range(5):
        assert rnd.intrinsic_reward(b.obs[i].numpy(), int(b.action[i]), b.next_obs[i].numpy()) == \
            pytest.approx(float(many[i]), rel=1e-6)
    assert rnd.intrinsic_reward(np.zeros(200), 2, b.next_obs[0]) == pytest.approx(float(many[0]), rel=1e-6)


def test_same_seed_same_networks_and_the_global_rng_is_untouched():
    state = torch.get_rng_state()
    a, b = RND(CuriosityConfig(), seed=7), RND(CuriosityConfig(), seed=7)
    assert torch.equal(torch.get_rng_state(), state)
    for key, value in a.predictor.state_dict().items():
        assert torch.equal(value, b.predictor.state_dict()[key])
    assert not torch.equal(a.target.state_dict()["0.weight"], a.predictor.state_dict()["0.weight"])
    assert a.predictor.sizes == (200, 64, 64, 64)


def test_state_dict_round_trip_continues_exactly(tmp_path):
    rng = np.random.default_rng(2)
    batches = [batch(rng) for _ in range(4)]
    first = RND(CuriosityConfig(), seed=1)
    for b in batches[:2]:
        first.update(b)
    first.save(tmp_path / "rnd.pt")
    second = RND(CuriosityConfig(), seed=99)
    second.load(tmp_path / "rnd.pt")
    assert [first.update(b) for b in batches[2:]] == [second.update(b) for b in batches[2:]]


def test_a_checkpoint_of_another_module_is_one_sentence():
    rnd, forward = RND(CuriosityConfig(), seed=0), Curiosity(CuriosityConfig(), seed=0)
    with pytest.raises(ValueError, match=r"holds the state of the 'forward' curiosity module, not of 'rnd'"):
        rnd.load_state_dict(forward.state_dict(), "The checkpoint's curiosity")
    with pytest.raises(ValueError, match=r"holds the state of the 'rnd' curiosity module, not of the paper's"):
        forward.load_state_dict(rnd.state_dict(), "The checkpoint's curiosity")


def test_make_curiosity_picks_the_module_and_refuses_an_unknown_one():
    assert isinstance(make_curiosity(CuriosityConfig()), Curiosity)
    assert isinstance(make_curiosity(CuriosityConfig(module="rnd")), RND)
    with pytest.raises(ValueError, match=r"^Unknown curiosity module 'novelty': use 'forward', 'rnd' or 'icm'\.$"):
        make_curiosity(CuriosityConfig(module="novelty"))
