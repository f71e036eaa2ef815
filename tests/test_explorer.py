"""The learned explorer: GAE by hand, its file and its refusals, a run that is the same every
time and resumes exactly, and compare testing it like any other policy."""

import json

import numpy as np
import pytest
import torch

from explore_kit.config import EnvConfig
from explore_kit.evaluate.compare import expand_policies, run_compare
from explore_kit.learn.checkpoints import load_policy
from explore_kit.learn.explorer_net import ExplorerNet, read_explorer, save_explorer
from explore_kit.learn.explorer_policy import load_explorer_policy
from explore_kit.learn.explorer_ppo import advantages
from explore_kit.learn.explorer_train import ExplorerTrainConfig, ExplorerTrainer
from explore_kit.world.map_view import ViewSpec

TINY = ExplorerTrainConfig(total_steps=4 * 16 * 4, n_envs=4, rollout_steps=16, maps_every=2,
                           train_maps=4, validation_maps=2, validate_every=2)


def test_gae_by_hand():
    # Two steps, one robot: r = (1, 2), V = (0.5, 1.0), V(s_2) = 4, gamma 0.5, lambda 0.5.
    rewards, values = np.array([[1.0], [2.0]]), np.array([[0.5], [1.0]])
    adv, ret = advantages(rewards, values, np.zeros((2, 1)), np.array([4.0]), 0.5, 0.5)
    d1 = 2.0 + 0.5 * 4.0 - 1.0                     # 3.0
    d0 = 1.0 + 0.5 * 1.0 - 0.5                     # 1.0
    assert adv[:, 0].tolist() == pytest.approx([d0 + 0.25 * d1, d1])
    assert ret[:, 0].tolist() == pytest.approx([d0 + 0.25 * d1 + 0.5, d1 + 1.0])
    # An episode end cuts the trace: nothing flows back from after it.
    adv, _ = advantages(rewards, values, np.array([[1.0], [0.0]]), np.array([4.0]), 0.5, 0.5)
    assert adv[0, 0] == pytest.approx(1.0 - 0.5)


def saved_explorer(tmp_path, name="explorer.pt"):
    spec = ViewSpec()
    net = ExplorerNet(spec.size, (8, 8), torch.Generator().manual_seed(0))
    return save_explorer(tmp_path / name, net, spec, n_beams=200)


def test_an_explorer_file_round_trips_and_is_refused_where_it_does_not_belong(tmp_path):
    path = saved_explorer(tmp_path)
    net, spec, payload = read_explorer(path, n_beams=200)
    assert net.hidden == (8, 8) and spec == ViewSpec() and payload["kind"] == "explorer"
    with pytest.raises(ValueError, match="trained on 200-beam scans; this env gives 100 beams"):
        read_explorer(path, n_beams=100)
    with pytest.raises(ValueError, match="holds a learned explorer, not a Q-network of the paper"):
        load_policy(path)  # what `explore-kit evaluate` loads
    torch.save({"layers.0.weight": torch.zeros(3, 200), "layers.0.bias": torch.zeros(3)}, tmp_path / "q.pt")
    with pytest.raises(ValueError, match="holds no learned explorer"):
        read_explorer(tmp_path / "q.pt")


def test_the_same_seed_gives_the_same_run_and_a_killed_run_resumes_exactly(tmp_path):
    ExplorerTrainer(TINY, tmp_path / "a").run(progress=False)
    ExplorerTrainer(TINY, tmp_path / "b").run(progress=False)

    def logs(folder, name="train.csv"):  # every column but the wall times
        return [line.split(",")[:9] for line in (tmp_path / folder / name).read_text().splitlines()]

    assert len(logs("a")) == 1 + TINY.rollouts and logs("a") == logs("b")
    assert logs("a", "validation.csv") == logs("b", "validation.csv")
    # Killed in its fourth rollout: the checkpoint is the one from the start of rollout 3.
    killed = ExplorerTrainer(TINY, tmp_path / "e")
    real_rollout, calls = killed.rollout, []

    def dying_rollout():
        calls.append(1)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real_rollout()

    killed.rollout = dying_rollout
    with pytest.raises(KeyboardInterrupt):
        killed.run(progress=False)
    assert len(logs("e")) == 1 + 3
    ExplorerTrainer(TINY, tmp_path / "e", resume=True).run(progress=False)
    assert logs("e") == logs("a") and logs("e", "validation.csv") == logs("a", "validation.csv")
    assert json.loads((tmp_path / "e" / "config.json").read_text())["reward"] == "explorer"
    with pytest.raises(ValueError, match="made with other settings"):
        ExplorerTrainer(TINY.__class__(**{**TINY.__dict__, "seed": 1}), tmp_path / "e", resume=True)


def test_compare_tests_an_explorer_like_any_policy(tmp_path):
    ExplorerTrainer(TINY, tmp_path / "runs" / "seed0").run(progress=False)
    specs = expand_policies(["spin", str(tmp_path / "runs")])
    assert [s.label for s in specs] == ["spin", "explorer"]
    outcomes = run_compare(specs, ["map2"], episodes=2, config=EnvConfig(sim="twin"), jobs=1, progress=False)
    explored = outcomes[("explorer", "map2")]
    assert explored is not None
    policy = load_explorer_policy(tmp_path / "runs" / "seed0" / "best.pt")
    policy.reset(0)
    assert policy.act(np.ones(200, dtype=np.float32), (1.0, 1.0, 0.0)) in (0, 1, 2)
