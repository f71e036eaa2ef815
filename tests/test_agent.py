"""Double DQN: targets (Eq. 6, 7), the replay memory, the hand-written backward pass, Adam,
target syncing, checkpoints and seeding."""

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from explore_kit.agent import (
    Adam, Batch, DDQNAgent, QNetwork, ReplayBuffer, double_dqn_target, dqn_target, load_policy,
    q_network_sizes, td_loss,
)
from explore_kit.config import AgentConfig


GAMMA = 0.99


def random_batch(rng, batch_size=16, obs_dim=200, n_actions=3) -> Batch:
    """A replay-like batch: ranges in [0, 1], rewards 0 or -100, done on the -100 rows."""
    done = (rng.random(batch_size) < 0.25).astype(np.float32)
    return Batch(torch.from_numpy(rng.random((batch_size, obs_dim), dtype=np.float32)),
                 torch.from_numpy(rng.integers(0, n_actions, batch_size)),
                 torch.from_numpy(-100.0 * done),
                 torch.from_numpy(rng.random((batch_size, obs_dim), dtype=np.float32)),
                 torch.from_numpy(done))


def linear_net(weight, bias) -> QNetwork:
    """A QNetwork without hidden layers, Q(s) = W s + b, with the given weights."""
    weight = torch.tensor(weight, dtype=torch.float32)
    net = QNetwork(weight.shape[1], weight.shape[0], hidden_sizes=(), generator=torch.Generator())
    with torch.no_grad():
        net.layers[0].weight.copy_(weight)
        net.layers[0].bias.copy_(torch.tensor(bias, dtype=torch.float32))
    return net


# --- targets -----------------------------------------------------------------------------------


def test_double_dqn_target_matches_eq7_by_hand_and_differs_from_eq6():
    # Q_online(s') = s' and Q_target(s') = (3 s'_0, 0.5 s'_1): they disagree on the best action.
    online = linear_net([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0])
    target = linear_net([[3.0, 0.0], [0.0, 0.5]], [0.0, 0.0])
    next_obs = torch.tensor([[1.0, 2.0], [1.0, 2.0], [4.0, 1.0]])
    reward = torch.tensor([0.5, -100.0, 0.0])
    done = torch.tensor([0.0, 1.0, 0.0])

    y_double = double_dqn_target(online, target, reward, next_obs, done, GAMMA)
    y_dqn = dqn_target(target, reward, next_obs, done, GAMMA)

    # Row 0: online picks a=1 (2 > 1), target values it 0.5 * 2 = 1; DQN takes max(3, 1) = 3.
    # Row 1: terminal, no bootstrap. Row 2: online picks a=0, target values it 3 * 4 = 12.
    expected_double = torch.tensor([0.5 + GAMMA * 1.0, -100.0, GAMMA * 12.0])
    expected_dqn = torch.tensor([0.5 + GAMMA * 3.0, -100.0, GAMMA * 12.0])
    torch.testing.assert_close(y_double, expected_double)
    torch.testing.assert_close(y_dqn, expected_dqn)
    assert y_double[0] < y_dqn[0]  # Eq. 6 overestimates where the nets disagree


def test_agent_td_target_is_eq7_with_its_own_nets():
    agent = DDQNAgent(AgentConfig(), seed=3)
    with torch.no_grad():  # make the target net differ from the online net
        agent.target.flat_params.add_(0.3 * torch.randn(agent.target.flat_params.shape,
                                                        generator=torch.Generator().manual_seed(1)))
    batch = random_batch(np.random.default_rng(0), batch_size=64)
    y = agent.td_target(batch.reward, batch.next_obs, batch.done)
    with torch.no_grad():
        q_online, q_target = agent.online(batch.next_obs), agent.target(batch.next_obs)
    for i in range(64):
        best = int(torch.argmax(q_online[i]))
        bootstrap = 0.0 if batch.done[i] else GAMMA * float(q_target[i, best])
        assert float(y[i]) == pytest.approx(float(batch.reward[i]) + bootstrap, abs=1e-4)
    y_dqn = agent.dqn_target(batch.reward, batch.next_obs, batch.done)
    disagree = (q_online.argmax(1) != q_target.argmax(1)) & (batch.done == 0)
    assert disagree.any()
    assert torch.all(y_dqn[disagree] > y[disagree])  # max over the target net is the larger one
    assert torch.equal(y_dqn[~disagree], y[~disagree])


def test_done_transitions_do_not_bootstrap():
    agent = DDQNAgent(AgentConfig(), seed=0)
    next_obs = torch.rand(4, 200, generator=torch.Generator().manual_seed(0))
    reward = torch.tensor([-100.0, -100.0, 0.0, 0.0])
    done = torch.tensor([1.0, 1.0, 0.0, 0.0])
    y = agent.td_target(reward, next_obs, done)
    assert torch.equal(y[:2], reward[:2])
    assert not torch.equal(y[2:], reward[2:])


# --- loss, backward pass, Adam -------------------------------------------------------------------


@pytest.mark.parametrize("loss", ["huber", "mse"])
def test_td_loss_gradient_matches_autograd(loss):
    q = torch.tensor([0.2, -3.0, 5.0, 0.9], requires_grad=True)
    target = torch.tensor([0.0, 0.0, 1.0, 0.0])
    value, grad = td_loss(q.detach(), target, loss)
    reference = F.huber_loss(q, target) if loss == "huber" else F.mse_loss(q, target)
    reference.backward()
    torch.testing.assert_close(value, reference.detach())
    torch.testing.assert_close(grad, q.grad)
    if loss == "huber":  # error clipping: large errors give a gradient of +-1 / B
        assert grad[1] == pytest.approx(-0.25) and grad[2] == pytest.approx(0.25)


def test_unknown_loss_is_refused():
    with pytest.raises(ValueError, match="huber"):
        DDQNAgent(AgentConfig(loss="l1"))


def test_hand_written_backward_matches_autograd():
    net = QNetwork(generator=torch.Generator().manual_seed(0))
    x = torch.rand(32, 200, generator=torch.Generator().manual_seed(1))
    grad_output = torch.randn(32, 3, generator=torch.Generator().manual_seed(2))
    net.backward(net.activations(x), grad_output)
    (net(x) * grad_output).sum().backward()  # dL/dy = grad_output
    for layer, weight_grad, bias_grad in zip(net.layers, net.weight_grads, net.bias_grads):
        torch.testing.assert_close(weight_grad, layer.weight.grad, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(bias_grad, layer.bias.grad, rtol=1e-5, atol=1e-6)
    assert net.flat_grads.abs().sum() > 0


def test_predict_gives_the_numbers_of_forward_without_a_graph():
    net = QNetwork(generator=torch.Generator().manual_seed(0))
    for x in (torch.rand(200), torch.rand(8, 200)):
        assert torch.equal(net.predict(x), net(x).detach())
        assert not net.predict(x).requires_grad and net(x).requires_grad


def test_adam_matches_torch_optim_adam():
    gen = torch.Generator().manual_seed(0)
    params = torch.randn(50, generator=gen)
    grads = torch.zeros(50)
    reference = torch.nn.Parameter(params.clone())
    ours = Adam(params, grads, lr=0.002)
    theirs = torch.optim.Adam([reference], lr=0.002, foreach=False)
    for _ in range(5):
        grads.copy_(torch.randn(50, generator=gen))
        reference.grad = grads.clone()
        ours.step()
        theirs.step()
    torch.testing.assert_close(params, reference.detach(), rtol=0, atol=1e-7)
    assert not torch.equal(params, reference.detach().new_zeros(50))


@pytest.mark.parametrize("loss", ["huber", "mse"])
def test_update_equals_autograd_with_torch_adam(loss):
    """The hand-written backward pass and Adam give the textbook update, step for step."""
    agent = DDQNAgent(AgentConfig(loss=loss), seed=0)
    online = QNetwork(generator=torch.Generator())
    online.load_state_dict(agent.online.state_dict())
    optimizer = torch.optim.Adam(online.parameters(), lr=agent.config.learning_rate, foreach=False)
    loss_fn = F.huber_loss if loss == "huber" else F.mse_loss
    rng = np.random.default_rng(0)
    for _ in range(10):
        batch = random_batch(rng, batch_size=64)
        ours = agent.update(batch)
        target = double_dqn_target(online, agent.target, batch.reward, batch.next_obs,
                                   batch.done, GAMMA)
        q = online(batch.obs).gather(1, batch.action.unsqueeze(1)).squeeze(1)
        reference = loss_fn(q, target)
        optimizer.zero_grad()
        reference.backward()
        optimizer.step()
        assert ours == pytest.approx(reference.item(), rel=1e-5)
    torch.testing.assert_close(agent.online.flat_params, online.flat_params, rtol=1e-5, atol=1e-6)


# --- replay memory -------------------------------------------------------------------------------


def test_replay_buffer_wraps_around_and_caps_its_length():
    buffer = ReplayBuffer(capacity=3, obs_dim=2, rng=np.random.default_rng(0))
    for i in range(5):
        buffer.add(np.full(2, i), i % 3, -float(i), np.full(2, i + 1), terminated=(i == 4))
    assert len(buffer) == 3
    assert sorted(buffer.obs[:, 0].tolist()) == [2.0, 3.0, 4.0]  # 0 and 1 were overwritten
    assert buffer.obs[0, 0] == 3.0 and buffer.obs[1, 0] == 4.0  # the oldest slots went first
    batch = buffer.sample(200)
    assert set(batch.obs[:, 0].tolist()) == {2.0, 3.0, 4.0}
    assert torch.equal(batch.next_obs[:, 0], batch.obs[:, 0] + 1)
    assert torch.equal(batch.reward, -batch.obs[:, 0])
    assert torch.equal(batch.done, (batch.obs[:, 0] == 4).float())
    assert batch.obs.dtype == torch.float32 and batch.action.dtype == torch.int64


def test_replay_buffer_samples_with_its_generator():
    def batch_of(seed):
        buffer = ReplayBuffer(100, 4, np.random.default_rng(seed))
        for i in range(100):
            buffer.add(np.full(4, i), 0, 0.0, np.full(4, i), False)
        return buffer.sample(32).obs[:, 0]

    assert torch.equal(batch_of(1), batch_of(1))
    assert not torch.equal(batch_of(1), batch_of(2))


def test_replay_buffer_state_dict_roundtrip():
    rng = np.random.default_rng(0)
    buffer = ReplayBuffer(10, 3, rng)
    for i in range(12):
        buffer.add(rng.random(3), i % 3, float(i), rng.random(3), i == 11)
    restored = ReplayBuffer(10, 3, np.random.default_rng(0))
    restored.load_state_dict(buffer.state_dict())
    assert len(restored) == 10 and restored.next_index == buffer.next_index
    assert np.array_equal(restored.next_obs, buffer.next_obs)
    with pytest.raises(ValueError, match="capacity 5"):
        ReplayBuffer(5, 3, rng).load_state_dict(buffer.state_dict())


def test_sampling_an_empty_buffer_is_refused():
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(10, 3, np.random.default_rng(0)).sample(4)


# --- acting ------------------------------------------------------------------------------------


def test_act_is_greedy_at_epsilon_zero_and_random_at_one():
    agent = DDQNAgent(AgentConfig(), seed=0)
    rng = np.random.default_rng(0)
    scans = rng.random((20, 200), dtype=np.float32)
    for scan in scans:
        assert agent.act(scan, 0.0, rng) == int(np.argmax(agent.q_values(scan)))
    random_actions = [agent.act(scans[0], 1.0, rng) for _ in range(300)]
    assert set(random_actions) == {0, 1, 2}
    replay = np.random.default_rng(7)
    first = [agent.act(scans[0], 0.5, replay) for _ in range(50)]
    replay = np.random.default_rng(7)
    assert first == [agent.act(scans[0], 0.5, replay) for _ in range(50)]


# --- updates and the target net ------------------------------------------------------------------


def test_update_lowers_the_td_loss_on_a_fixed_batch():
    agent = DDQNAgent(AgentConfig(), seed=0)
    rng = np.random.default_rng(0)
    batch = random_batch(rng, batch_size=64)._replace(  # terminal rows: fixed targets in [-1, 1]
        reward=torch.from_numpy(rng.uniform(-1, 1, 64).astype(np.float32)), done=torch.ones(64))
    losses = [agent.update(batch) for _ in range(50)]
    assert losses[-1] < 0.2 * losses[0]


def test_target_net_stays_fixed_between_syncs_and_copies_on_sync():
    agent = DDQNAgent(AgentConfig(), seed=0)
    assert torch.equal(agent.target.flat_params, agent.online.flat_params)  # starts synced
    target_before = agent.target.flat_params.clone()
    online_before = agent.online.flat_params.clone()
    rng = np.random.default_rng(0)
    for _ in range(5):
        agent.update(random_batch(rng, batch_size=64))
    assert torch.equal(agent.target.flat_params, target_before)
    assert not torch.equal(agent.online.flat_params, online_before)
    agent.sync_target()
    for online_layer, target_layer in zip(agent.online.layers, agent.target.layers):
        assert torch.equal(online_layer.weight, target_layer.weight)
        assert torch.equal(online_layer.bias, target_layer.bias)


def test_same_seed_same_weights_and_losses_other_seed_other_weights():
    def run(seed):
        agent = DDQNAgent(AgentConfig(), seed=seed)
        weights = {k: v.clone() for k, v in agent.online.state_dict().items()}
        rng = np.random.default_rng(0)
        losses = [agent.update(random_batch(rng, batch_size=64)) for _ in range(4)]
        return weights, losses, agent.online.flat_params.clone()

    weights_a, losses_a, final_a = run(5)
    weights_b, losses_b, final_b = run(5)
    weights_c, losses_c, _ = run(6)
    assert all(torch.equal(weights_a[k], weights_b[k]) for k in weights_a)
    assert losses_a == losses_b
    assert torch.equal(final_a, final_b)
    assert not torch.equal(weights_a["layers.0.weight"], weights_c["layers.0.weight"])
    assert losses_a != losses_c


def test_seeding_leaves_the_global_torch_rng_alone():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    DDQNAgent(AgentConfig(), seed=0)
    assert torch.equal(torch.rand(3), expected)


# --- checkpoints ---------------------------------------------------------------------------------


def test_save_then_load_policy_and_agent_roundtrip(tmp_path):
    agent = DDQNAgent(AgentConfig(), seed=0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        agent.update(random_batch(rng, batch_size=64))
    path = tmp_path / "policy.pt"
    agent.save(path)

    policy = load_policy(path)
    assert isinstance(policy, QNetwork) and policy.sizes == (200, 64, 64, 3)
    scans = torch.rand(10, 200, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        assert torch.equal(policy(scans), agent.online(scans))

    # A restored agent continues exactly as the original (weights, target, Adam moments).
    restored = DDQNAgent(AgentConfig(), seed=99)
    restored.load(path)
    batch = random_batch(rng, batch_size=64)
    assert restored.update(batch) == agent.update(batch)
    assert torch.equal(restored.online.flat_params, agent.online.flat_params)


def test_missing_checkpoint_raises_file_not_found_naming_it(tmp_path):
    path = tmp_path / "nothing_here.pt"
    with pytest.raises(FileNotFoundError, match="nothing_here.pt"):
        load_policy(path)


@pytest.mark.parametrize("content", [b"not a torch file", b""])
def test_corrupt_checkpoint_raises_value_error_naming_it(tmp_path, content):
    path = tmp_path / "broken.pt"
    path.write_bytes(content)
    with pytest.raises(ValueError, match="broken.pt"):
        load_policy(path)


def test_truncated_checkpoint_raises_value_error(tmp_path):
    good = tmp_path / "good.pt"
    DDQNAgent(AgentConfig(), seed=0).save(good)
    cut = tmp_path / "cut.pt"
    cut.write_bytes(good.read_bytes()[:2000])
    with pytest.raises(ValueError, match="cut.pt"):
        load_policy(cut)


def test_mismatched_checkpoints_raise_value_error(tmp_path):
    small = tmp_path / "small.pt"
    DDQNAgent(AgentConfig(hidden_sizes=(32,)), seed=0).save(small)
    assert load_policy(small).sizes == (200, 32, 3)  # a policy reads its sizes from the file
    with pytest.raises(ValueError, match=r"small\.pt.*\(200, 32, 3\)"):
        DDQNAgent(AgentConfig(), seed=0).load(small)

    wrong_keys = tmp_path / "wrong_keys.pt"
    torch.save({"online": {"fc.weight": torch.zeros(3, 200)}}, wrong_keys)
    with pytest.raises(ValueError, match="wrong_keys.pt"):
        load_policy(wrong_keys)

    wrong_shapes = tmp_path / "wrong_shapes.pt"
    state = DDQNAgent(AgentConfig(), seed=0).state_dict()
    state["online"]["layers.1.weight"] = torch.zeros(64, 32)
    torch.save(state, wrong_shapes)
    with pytest.raises(ValueError, match="wrong_shapes.pt.*layers.1"):
        load_policy(wrong_shapes)
    with pytest.raises(ValueError, match="wrong_shapes.pt"):
        DDQNAgent(AgentConfig(), seed=0).load(wrong_shapes)


def test_q_network_sizes_reads_the_architecture():
    assert q_network_sizes(QNetwork(10, 4, (8, 6), torch.Generator()).state_dict()) == (10, 8, 6, 4)
    with pytest.raises(ValueError):
        q_network_sizes({})


def _save_net(path, n_inputs, n_actions, hidden=(8,)):
    torch.save(QNetwork(n_inputs, n_actions, hidden, torch.Generator().manual_seed(0)).state_dict(), path)
    return path


@pytest.mark.parametrize("n_inputs, n_actions", [(100, 3), (200, 5), (200, 1), (201, 2)])
def test_a_policy_of_the_wrong_size_is_refused_at_load(tmp_path, n_inputs, n_actions):
    path = _save_net(tmp_path / "other.pt", n_inputs, n_actions)
    with pytest.raises(ValueError) as err:
        load_policy(path)
    assert str(err.value) == (
        f"Checkpoint {path} maps {n_inputs} inputs to {n_actions} actions; expected 200 inputs "
        f"(one range per LiDAR beam, EnvConfig.n_beams) and 3 actions.")
    # The caller states what its env needs; None leaves a size unchecked.
    assert load_policy(path, n_inputs=n_inputs, n_actions=n_actions).sizes == (n_inputs, 8, n_actions)
    assert load_policy(path, n_inputs=None, n_actions=None).sizes == (n_inputs, 8, n_actions)
    with pytest.raises(ValueError, match="expected any number of inputs .* and 4 actions"):
        load_policy(path, n_inputs=None, n_actions=4)


def test_the_defaults_accept_the_kits_own_nets(tmp_path):
    from explore_kit.config import EnvConfig, paper, quick

    assert EnvConfig().n_beams == 200 and quick().env.n_beams == paper().env.n_beams == 200
    path = tmp_path / "agent.pt"
    DDQNAgent(AgentConfig(), obs_dim=EnvConfig().n_beams, n_actions=3, seed=0).save(path)
    assert load_policy(path).sizes == (200, 64, 64, 3)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_a_policy_with_non_finite_weights_is_refused(tmp_path, bad):
    agent = DDQNAgent(AgentConfig(), seed=0)
    state = agent.state_dict()
    state["online"]["layers.1.weight"][3, :2] = bad
    path = tmp_path / "diverged.pt"
    torch.save(state, path)
    with pytest.raises(ValueError) as err:
        load_policy(path)
    assert str(err.value) == (f"Checkpoint {path} holds 2 NaN or infinite weights in "
                              f"layers.1.weight (of 4096), so its Q-values are not numbers.")
    bare = tmp_path / "bare.pt"  # a bare state_dict too
    torch.save(state["online"], bare)
    with pytest.raises(ValueError, match="bare.pt holds 2 NaN or infinite weights"):
        load_policy(bare)


@pytest.mark.skipif(not __import__("os").path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_disk_while_saving_is_an_os_error_naming_the_file():
    # /dev/full answers every write with ENOSPC; torch.save turns that into a RuntimeError.
    with pytest.raises(OSError) as err:
        DDQNAgent(AgentConfig(), seed=0).save("/dev/full")
    assert err.value.filename == "/dev/full" and "is the disk full?" in err.value.strerror
