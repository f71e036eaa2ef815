"""ReplayBuffer.stored and .head: the stored transitions in order, whole, without drawing."""

import numpy as np
import pytest
import torch

from explore_kit.learn.replay import ReplayBuffer


def filled(capacity: int, added: int, obs_dim: int = 4) -> ReplayBuffer:
    """A buffer that saw transitions 0, 1, ..., added - 1 (obs all equal to the number)."""
    memory = ReplayBuffer(capacity, obs_dim, np.random.default_rng(0))
    for t in range(added):
        memory.add(np.full(obs_dim, t), t % 3, float(-t), np.full(obs_dim, t + 1), t % 5 == 4)
    return memory


def test_stored_is_every_transition_once_oldest_first():
    memory = filled(10, 6)
    batch = memory.stored()
    assert batch.obs[:, 0].tolist() == [0, 1, 2, 3, 4, 5]
    assert batch.action.tolist() == [0, 1, 2, 0, 1, 2] and batch.reward.tolist() == [0, -1, -2, -3, -4, -5]
    assert batch.next_obs[:, 0].tolist() == [1, 2, 3, 4, 5, 6] and batch.done.tolist() == [0, 0, 0, 0, 1, 0]
    assert memory.stored(2).obs[:, 0].tolist() == [0, 1]
    # sample draws with replacement: 6 draws of 6 transitions repeat some (seeded), stored never does
    assert len(set(memory.sample(6).obs[:, 0].tolist())) < 6


def test_stored_of_a_wrapped_buffer_starts_at_the_oldest_kept():
    memory = filled(4, 7)                       # kept: 3, 4, 5, 6
    assert memory.stored().obs[:, 0].tolist() == [3, 4, 5, 6]
    assert memory.stored(3).obs[:, 0].tolist() == [3, 4, 5]


def test_head_is_a_smaller_memory_of_the_oldest_with_its_own_draws():
    memory = filled(10, 8)
    small = memory.head(3, np.random.default_rng(1))
    assert len(small) == 3 and small.capacity == 3
    assert torch.equal(small.stored().obs, memory.stored(3).obs)
    assert set(small.sample(50).obs[:, 0].tolist()) == {0.0, 1.0, 2.0}
    small.add(np.full(4, 99), 0, 0.0, np.full(4, 99), False)     # a copy: the original is untouched
    assert memory.stored(3).obs[:, 0].tolist() == [0, 1, 2]


@pytest.mark.parametrize("n", [0, 9, -1, 2.5, True])
def test_a_count_outside_the_stored_transitions_is_refused_in_one_sentence(n):
    memory = filled(10, 8)
    with pytest.raises(ValueError, match="between 1 and the 8 stored transitions"):
        memory.stored(n)
    with pytest.raises(ValueError, match="between 1 and the 8 stored transitions"):
        memory.head(n, np.random.default_rng(0))
