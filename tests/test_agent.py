"""Double DQN: targets (Eq. 6, 7), the replay memory, the update of both backends, target
syncing, checkpoints and seeding. (The fast backend's own pieces and the agreement of the two
backends: test_fastnets.py.)"""

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch.nn.utils import parameters_to_vector

from explore_kit.learn.agent import DDQNAgent, double_dqn_target, dqn_target, td_loss
from explore_kit.learn.checkpoints import load_policy, q_network_sizes
from explore_kit.learn.nets import MLP, QNetwork
from explore_kit.learn.replay import Batch, ReplayBuffer
from explore_kit.config import AgentConfig
from explore_kit.learn.fast.flat_nets import FlatMLP


GAMMA = 0.99
BACKENDS = ["torch", "fast"]


def weights(net) -> torch.Tensor:
    """All weights of a net in one vector (a copy), layer by layer, weight before bias."""
    return parameters_to_vector(net.parameters()).detach().clone()


def random_batch(rng, batch_size=16, obs_dim=200, n_actions=3) -> Batch:
    """A replay-like batch: ranges in [0, 1], rewards 0 or -100, done on the -100 rows."""
    done = (rng.random(batch_size) < 0.25).astype(np.float32)
    return Batch(torch.from_numpy(rng.random((batch_size, obs_dim), dtype=np.float32)),
                 torch.from_numpy(rng.integers(0, n_actions, batch_size)),
                 torch.from_numpy(-100.0 * done),
                 torch.from_numpy(rng.random((batch_size, obs_dim), dtype=np.float32)),
                 torch.from_numpy(done))


def linear_net(weight, bias, backend="torch") -> QNetwork:
    """A QNetwork without hidden layers, Q(s) = W s + b, with the given weights."""
    weight = torch.tensor(weight, dtype=torch.float32)
    net = QNetwork(weight.shape[1], weight.shape[0], hidden_sizes=(), generator=torch.Generator(),
                   backend=backend)
    with torch.no_grad():
        net.layers[0].weight.copy_(weight)
        net.layers[0].bias.copy_(torch.tensor(bias, dtype=torch.float32))
    return net


# --- targets -----------------------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
def test_double_dqn_target_matches_eq7_by_hand_and_differs_from_eq6(backend):
    # Q_online(s') = s' and Q_target(s') = (3 s'_0, 0.5 s'_1): they disagree on the best action.
    online = linear_net([[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0], backend)
    target = linear_net([[3.0, 0.0], [0.0, 0.5]], [0.0, 0.0], backend)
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
    assert not y_double.requires_grad and not y_dqn.requires_grad  # targets are held fixed


@pytest.mark.parametrize("backend", BACKENDS)
def test_agent_td_target_is_eq7_with_its_own_nets(backend):
    agent = DDQNAgent(AgentConfig(backend=backend), seed=3)
    noise = torch.Generator().manual_seed(1)
    with torch.no_grad():  # make the target net differ from the online net
        for p in agent.target.parameters():
            p.add_(0.3 * torch.randn(p.shape, generator=noise))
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


@pytest.mark.parametrize("backend", BACKENDS)
def test_agent_config_target_picks_eq6_or_eq7_for_the_update(backend):
    """AgentConfig.target: "double" (the default) regresses on Eq. 7, "dqn" on Eq. 6, with
    either backend; the update of a "dqn" agent is the update on the Eq. 6 target."""
    assert AgentConfig().target == "double"
    batch = random_batch(np.random.default_rng(0), batch_size=64)
    agents = {kind: DDQNAgent(AgentConfig(backend=backend, target=kind), seed=3) for kind in ("double", "dqn")}
    noise = torch.Generator().manual_seed(1)
    offsets = [0.3 * torch.randn(p.shape, generator=noise) for p in agents["double"].target.parameters()]
    for agent in agents.values():  # the same target net, different from the online net
        with torch.no_grad():
            for p, offset in zip(agent.target.parameters(), offsets):
                p.add_(offset)
    double, dqn = agents["double"], agents["dqn"]
    y_eq7 = double_dqn_target(double.online, double.target, batch.reward, batch.next_obs, batch.done, GAMMA)
    y_eq6 = dqn_target(dqn.target, batch.reward, batch.next_obs, batch.done, GAMMA)
    assert torch.equal(double.td_target(batch.reward, batch.next_obs, batch.done), y_eq7)
    assert torch.equal(dqn.td_target(batch.reward, batch.next_obs, batch.done), y_eq6)
    assert not torch.equal(y_eq6, y_eq7)
    # update() regresses on td_target: the first loss is the TD loss on that target.
    for agent, y in ((double, y_eq7), (dqn, y_eq6)):
        with torch.no_grad():
            q = agent.online(batch.obs).gather(1, batch.action.unsqueeze(1)).squeeze(1)
        assert agent.update(batch) == pytest.approx(float(td_loss(q, y, agent.config.loss)), rel=1e-5)


def test_an_unknown_target_is_refused():
    with pytest.raises(ValueError, match="AgentConfig.target 'triple'"):
        DDQNAgent(AgentConfig(target="triple"))


@pytest.mark.parametrize("backend", BACKENDS)
def test_done_transitions_do_not_bootstrap(backend):
    agent = DDQNAgent(AgentConfig(backend=backend), seed=0)
    next_obs = torch.rand(4, 200, generator=torch.Generator().manual_seed(0))
    reward = torch.tensor([-100.0, -100.0, 0.0, 0.0])
    done = torch.tensor([1.0, 1.0, 0.0, 0.0])
    y = agent.td_target(reward, next_obs, done)
    assert torch.equal(y[:2], reward[:2])
    assert not torch.equal(y[2:], reward[2:])


# --- loss, networks, the update -------------------------------------------------------------------


def test_td_loss_by_hand():
    q = torch.tensor([0.5, -3.0, 5.0, 0.0])
    target = torch.tensor([0.0, 0.0, 1.0, 0.0])
    # Huber: 0.5 d^2 for |d| <= 1, |d| - 0.5 beyond: (0.125 + 2.5 + 3.5 + 0) / 4.
    assert float(td_loss(q, target, "huber")) == pytest.approx((0.125 + 2.5 + 3.5) / 4)
    assert float(td_loss(q, target, "mse")) == pytest.approx((0.25 + 9 + 16) / 4)
    assert float(td_loss(q, target)) == float(td_loss(q, target, "huber"))  # the default


@pytest.mark.parametrize("backend", BACKENDS)
def test_unknown_loss_or_backend_is_refused(backend):
    with pytest.raises(ValueError, match="huber"):
        DDQNAgent(AgentConfig(loss="l1", backend=backend))
    with pytest.raises(ValueError, match="huber"):
        td_loss(torch.zeros(2), torch.zeros(2), "l1")
    with pytest.raises(ValueError, match="'torch'.*'fast'"):
        DDQNAgent(AgentConfig(backend="numpy"))


def test_the_torch_backend_is_nn_sequential_and_the_fast_one_a_flat_mlp():
    torch_agent = DDQNAgent(AgentConfig(backend="torch"), seed=0)
    fast_agent = DDQNAgent(AgentConfig(backend="fast"), seed=0)
    assert isinstance(torch_agent.online.layers, torch.nn.Sequential)
    assert isinstance(torch_agent.online.layers, MLP)
    assert isinstance(torch_agent.optimizer, torch.optim.Adam)
    assert isinstance(fast_agent.online.layers, FlatMLP)
    assert AgentConfig().backend == "fast"  # the default: the reference run's numbers
    assert DDQNAgent(AgentConfig(), seed=0).backend == "fast"
    relus = [m for m in torch_agent.online.layers if isinstance(m, torch.nn.ReLU)]
    assert len(relus) == 2  # after each hidden layer, none after the output


@pytest.mark.parametrize("backend", BACKENDS)
def test_predict_gives_the_numbers_of_forward_without_a_graph(backend):
    net = QNetwork(generator=torch.Generator().manual_seed(0), backend=backend)
    for x in (torch.rand(200), torch.rand(8, 200)):
        assert torch.equal(net.predict(x), net(x).detach())
        assert not net.predict(x).requires_grad and net(x).requires_grad


@pytest.mark.parametrize("loss", ["huber", "mse"])
def test_torch_update_is_one_adam_step_on_the_td_loss(loss):
    """The torch backend's update is the textbook step: autograd and torch.optim.Adam on a copy
    of the net give the same loss and weights."""
    agent = DDQNAgent(AgentConfig(loss=loss, backend="torch"), seed=0)
    online = QNetwork(generator=torch.Generator())
    online.load_state_dict(agent.online.state_dict())
    optimizer = torch.optim.Adam(online.parameters(), lr=agent.config.learning_rate, foreach=False)
    loss_fn = F.huber_loss if loss == "huber" else F.mse_loss
    rng = np.random.default_rng(0)
    for _ in range(10):
        batch = random_batch(rng, batch_size=64)
        ours = agent.update(batch)
        with torch.no_grad():
            q_next = online(batch.next_obs)
            best = q_next.argmax(1, keepdim=True)
            target = batch.reward + GAMMA * (1 - batch.done) * agent.target(batch.next_obs).gather(
                1, best).squeeze(1)
        q = online(batch.obs).gather(1, batch.action.unsqueeze(1)).squeeze(1)
        reference = loss_fn(q, target)
        optimizer.zero_grad()
        reference.backward()
        optimizer.step()
        assert ours == pytest.approx(reference.item(), rel=1e-5)
    torch.testing.assert_close(weights(agent.online), weights(online), rtol=1e-5, atol=1e-6)
    assert not torch.equal(weights(agent.online), weights(agent.target))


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


@pytest.mark.parametrize("backend", BACKENDS)
def test_act_is_greedy_at_epsilon_zero_and_random_at_one(backend):
    agent = DDQNAgent(AgentConfig(backend=backend), seed=0)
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


@pytest.mark.parametrize("backend", BACKENDS)
def test_update_lowers_the_td_loss_on_a_fixed_batch(backend):
    agent = DDQNAgent(AgentConfig(backend=backend), seed=0)
    rng = np.random.default_rng(0)
    batch = random_batch(rng, batch_size=64)._replace(  # terminal rows: fixed targets in [-1, 1]
        reward=torch.from_numpy(rng.uniform(-1, 1, 64).astype(np.float32)), done=torch.ones(64))
    losses = [agent.update(batch) for _ in range(50)]
    assert losses[-1] < 0.2 * losses[0]


@pytest.mark.parametrize("backend", BACKENDS)
def test_target_net_stays_fixed_between_syncs_and_copies_on_sync(backend):
    agent = DDQNAgent(AgentConfig(backend=backend), seed=0)
    assert torch.equal(weights(agent.target), weights(agent.online))  # starts synced
    target_before, online_before = weights(agent.target), weights(agent.online)
    rng = np.random.default_rng(0)
    for _ in range(5):
        agent.update(random_batch(rng, batch_size=64))
    assert torch.equal(weights(agent.target), target_before)
    assert not torch.equal(weights(agent.online), online_before)
    agent.sync_target()
    assert torch.equal(weights(agent.target), weights(agent.online))
    scans = torch.rand(4, 200, generator=torch.Generator().manual_seed(0))
    assert torch.equal(agent.target.predict(scans), agent.online.predict(scans))
    agent.update(random_batch(rng, batch_size=64))  # a copy, not the same tensors
    assert not torch.equal(weights(agent.target), weights(agent.online))


@pytest.mark.parametrize("backend", BACKENDS)
def test_same_seed_same_weights_and_losses_other_seed_other_weights(backend):
    def run(seed):
        agent = DDQNAgent(AgentConfig(backend=backend), seed=seed)
        initial = {k: v.clone() for k, v in agent.online.state_dict().items()}
        rng = np.random.default_rng(0)
        losses = [agent.update(random_batch(rng, batch_size=64)) for _ in range(4)]
        return initial, losses, weights(agent.online)

    weights_a, losses_a, final_a = run(5)
    weights_b, losses_b, final_b = run(5)
    weights_c, losses_c, _ = run(6)
    assert all(torch.equal(weights_a[k], weights_b[k]) for k in weights_a)
    assert losses_a == losses_b
    assert torch.equal(final_a, final_b)
    assert not torch.equal(weights_a["layers.0.weight"], weights_c["layers.0.weight"])
    assert losses_a != losses_c


@pytest.mark.parametrize("backend", BACKENDS)
def test_seeding_leaves_the_global_torch_rng_alone(backend):
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    DDQNAgent(AgentConfig(backend=backend), seed=0)
    assert torch.equal(torch.rand(3), expected)


# --- checkpoints ---------------------------------------------------------------------------------


@pytest.mark.parametrize("saved_with", BACKENDS)
@pytest.mark.parametrize("loaded_with", BACKENDS)
def test_save_then_load_policy_and_agent_roundtrip(tmp_path, saved_with, loaded_with):
    """A file of either backend loads into either: the policy, and an agent that goes on as
    the original would (weights, target, Adam moments)."""
    agent = DDQNAgent(AgentConfig(backend=saved_with), seed=0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        agent.update(random_batch(rng, batch_size=64))
    path = tmp_path / "policy.pt"
    agent.save(path)

    policy = load_policy(path, backend=loaded_with)
    assert isinstance(policy, QNetwork) and policy.sizes == (200, 64, 64, 3)
    assert policy.backend == loaded_with and not policy.training
    scans = torch.rand(10, 200, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        assert torch.equal(policy(scans), agent.online(scans))

    restored = DDQNAgent(AgentConfig(backend=loaded_with), seed=99)
    restored.load(path)
    assert torch.equal(weights(restored.target), weights(agent.target))
    batch = random_batch(rng, batch_size=64)
    if saved_with == loaded_with:  # the same code: the same bits
        assert restored.update(batch) == agent.update(batch)
        assert torch.equal(weights(restored.online), weights(agent.online))
    else:  # the same numbers (test_fastnets.py explains the tolerance)
        assert restored.update(batch) == pytest.approx(agent.update(batch), rel=1e-5)
        torch.testing.assert_close(weights(restored.online), weights(agent.online),
                                   rtol=1e-5, atol=1e-6)
    assert restored.state_dict()["optimizer"]["steps"] == 4


def test_the_reference_runs_checkpoints_load_with_both_backends():
    from explore_kit.store.reference import has_reference, policy_path

    if not has_reference():
        pytest.skip("results/ holds no reference run")
    path = policy_path("curiosity")
    scans = torch.rand(10, 200, generator=torch.Generator().manual_seed(0))
    fast, slow = load_policy(path, backend="fast"), load_policy(path, backend="torch")
    assert torch.equal(fast.predict(scans), slow.predict(scans))
    agent = DDQNAgent(AgentConfig(backend="torch"), seed=0)
    agent.load(path)  # written by the flat-tensor code, Adam state included
    assert torch.equal(agent.online.predict(scans), fast.predict(scans))
    assert agent.state_dict()["optimizer"]["steps"] > 0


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
