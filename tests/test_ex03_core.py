"""Notebook 03's core a student writes (the Double DQN target, the replay memory, epsilon-greedy)
and `train_your_agent`, which plugs them into the paper's training loop on the twin world:
the reference pieces give the library's training bit for bit, pieces that fail their check
are replaced by the library's, and the first-vs-last comparison decides nothing from too few
episodes."""

import math

import numpy as np
import pytest

from explore_kit.course import ex03_double_dqn as ex03
from explore_kit.course import ex03_training as lab03
from explore_kit.learn import train


def ref_td_target(q_online_next, q_target_next, reward, done, gamma):
    rows = np.arange(len(reward))
    return reward + gamma * (1 - done) * q_target_next[rows, q_online_next.argmax(axis=1)]


from test_exercises import RefBuffer03 as RefBuffer  # noqa: E402  (the reference replay memory, one copy)


def ref_epsilon_greedy(q_values, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q_values)))
    return int(np.argmax(q_values))


def without_times(rows):
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


def same_rows(a, b):
    """Equal log rows (NaN equal to NaN), the wall times left out."""
    return len(a) == len(b) and all(
        x.keys() == y.keys() and all(x[k] == y[k] or (isinstance(x[k], float) and math.isnan(x[k])
                                                      and math.isnan(y[k])) for k in x)
        for x, y in zip(without_times(a), without_times(b)))


def test_the_library_pieces_give_train_trains_rows():
    config = lab03.lab_config(4)
    assert same_rows(lab03.train_your_agent(config=config, seed=1)[0], train.train(config, seed=1, progress=False))


def test_the_reference_pieces_give_the_librarys_training_bit_for_bit():
    config = lab03.lab_config(6)
    mine, agent = lab03.train_your_agent(ref_td_target, RefBuffer, ref_epsilon_greedy, config=config)
    library, library_agent = lab03.train_your_agent(config=config)
    assert same_rows(mine, library)
    assert sum(not math.isnan(r["loss_q"]) for r in mine) >= 4     # it learned, not only drove
    mine_greedy, library_greedy = lab03.greedy_episodes(agent, config, 3), lab03.greedy_episodes(library_agent, config, 3)
    assert all(np.array_equal(mine_greedy[k], library_greedy[k]) for k in mine_greedy)


def test_a_wrong_piece_changes_the_training():
    """The plug is live: the DQN target in place of Eq. 7 trains other weights."""
    def dqn(q_online_next, q_target_next, reward, done, gamma):
        return reward + gamma * (1 - done) * q_target_next.max(axis=1)
    config = lab03.lab_config(6)
    assert not same_rows(lab03.train_your_agent(dqn, config=config)[0], lab03.train_your_agent(config=config)[0])


def test_pieces_that_fail_their_check_are_replaced_by_the_librarys(capsys):
    def stub(*args):
        raise NotImplementedError

    use = lab03.pieces_to_use(stub, None, ref_epsilon_greedy)
    out = capsys.readouterr().out
    assert use["td_target"] is None and use["epsilon_greedy"] is ref_epsilon_greedy
    assert use["buffer_class"] is train.ReplayBuffer
    assert "td_target: the library's" in out and "epsilon_greedy: yours" in out
    assert lab03.pieces_to_use(ref_td_target, RefBuffer, None)["buffer_class"] is RefBuffer


def test_the_lab_config_is_the_papers_on_the_twin_with_a_scaled_decay():
    config = lab03.lab_config()
    assert (config.episodes, config.env.sim, config.env.max_steps) == (200, "twin", 400)
    assert config.agent.epsilon_decay_episodes == 60 and config.agent.batch_size == 64
    with pytest.raises(ValueError, match="episodes must be an int"):
        lab03.lab_config(0)


def test_first_vs_last_decides_only_from_ten_episodes_a_side():
    rows = [{"steps": float(s)} for s in [10] * 20 + [100] * 20]
    big = lab03.first_vs_last(rows, "steps", n=20)
    assert (big["first"], big["last"], big["verdict"]) == (10.0, 100.0, "higher at the end")
    few = lab03.first_vs_last(rows[15:25], "steps", n=20)     # 5 a side
    assert few["n"] == 5 and few["verdict"].startswith("too few to decide")
    noisy = lab03.first_vs_last([{"steps": float(s)} for s in np.random.default_rng(0).normal(size=40)], "steps")
    assert noisy["verdict"] == "not decided" and noisy["low"] < 0 < noisy["high"]
    with pytest.raises(ValueError, match="no column"):
        lab03.first_vs_last(rows, "area")


def test_the_epsilon_check_is_anchored_to_the_librarys_act():
    """The frequencies the check compares with are DDQNAgent.act's: 1 - eps + eps/3 greedy."""
    freq = ex03.action_frequencies(ex03._library_act, (0.0, 2.0, 1.0), 0.6, 20000, seed=0)
    assert abs(freq[1] - (0.4 + 0.2)) < 0.02 and abs(freq[0] - 0.2) < 0.02


def test_the_buffer_storage_refuses_a_bad_capacity():
    with pytest.raises(ValueError, match="capacity must be at least 1"):
        ex03.BufferArrays(0, 200, np.random.default_rng(0))


def test_greedy_episodes_give_one_episode_per_validation_start_and_refuse_too_many():
    config = lab03.lab_config(1)
    agent = lab03.PluggedAgent(config.agent, seed=0)
    greedy = lab03.greedy_episodes(agent, config, 4)
    assert all(v.shape == (4,) for v in greedy.values()) and (greedy["explored_m2"] > 0).all()
    assert ((greedy["steps"] == config.env.max_steps) | greedy["collided"]).all()
    with pytest.raises(ValueError, match="validation starts, fewer than"):
        lab03.greedy_episodes(agent, config, 10_000)


def test_record_greedy_episode_logs_one_episode_and_refuses_a_bad_start(tmp_path):
    from explore_kit.show.recording import Recorder, read_recording

    config = lab03.lab_config(1)
    agent = lab03.PluggedAgent(config.agent, seed=0)
    path = tmp_path / "greedy.rrd"
    with Recorder(path) as recorder:
        row = lab03.record_greedy_episode(agent, recorder, config, start=2)
    assert row == {**row, "steps": lab03.greedy_episodes(agent, config, 3)["steps"][2]}
    assert path.stat().st_size > 0 and read_recording(path) is not None
    with pytest.raises(ValueError, match="start must be a validation start number"):
        lab03.record_greedy_episode(agent, Recorder(), config, start=-1)
