import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from explore_kit.config import EnvConfig, quick
from explore_kit.learn.train import (LOG_COLUMNS, epsilon_at, evaluate, random_policy_baseline, read_log,
                               train)


def tiny(episodes=4):
    """A few short episodes: enough for the buffer to fill a batch and updates to run."""
    config = quick()
    return replace(config, episodes=episodes, eval_episodes=2, env=EnvConfig(max_steps=40))


def strip_wall_time(path):
    """The CSV without its last column (wall_s), which is the only one allowed to differ."""
    return [line.rsplit(",", 1)[0] for line in path.read_text().splitlines()]


@pytest.mark.parametrize("reward", ["extrinsic", "curiosity"])
def test_quick_training_writes_the_log_and_both_policies(tmp_path, reward):
    rows = train(tiny(), reward=reward, seed=0, out_dir=tmp_path, progress=False)
    assert len(rows) == 4
    for name in ("log.csv", "best.pt", "last.pt", "config.json"):
        assert (tmp_path / name).exists()
    header = (tmp_path / "log.csv").read_text().splitlines()[0]
    assert header == ",".join(LOG_COLUMNS)
    logged = read_log(tmp_path / "log.csv")
    assert [r["steps"] for r in logged] == [r["steps"] for r in rows]
    assert all(1 <= r["steps"] <= 40 for r in logged)
    assert any(not math.isnan(r["loss_q"]) for r in logged)  # updates ran
    if reward == "curiosity":
        assert all(r["return_intrinsic"] > 0 for r in logged)
        assert any(not math.isnan(r["loss_forward"]) for r in logged)
    else:
        assert all(math.isnan(r["return_intrinsic"]) for r in logged)
    # best.pt loads and acts on Map-2.
    test_rows = evaluate(tmp_path / "best.pt", map="map2", episodes=2, seed=0, config=tiny())
    assert len(test_rows) == 2 and all(r["steps"] >= 1 for r in test_rows)


def test_validation_keeps_the_best_greedy_policy_and_leaves_training_untouched(tmp_path):
    """best.pt is the weights of the validation check with the most explored area,
    best_paper.pt those of the longest training episode; validating changes no log value."""
    from explore_kit.learn.checkpoints import load_policy
    from explore_kit.learn.policies import QPolicy
    from explore_kit.evaluate.protocol import run_on_starts
    from explore_kit.world.starts import load_start_set

    config = replace(tiny(episodes=9), validation_every=3, validation_starts=2)
    train(config, reward="extrinsic", seed=1, out_dir=tmp_path / "val", progress=False)
    train(replace(config, selection="paper"), reward="extrinsic", seed=1,
          out_dir=tmp_path / "paper", progress=False)
    assert strip_wall_time(tmp_path / "val" / "log.csv") == strip_wall_time(tmp_path / "paper" / "log.csv")
    checks = read_log(tmp_path / "val" / "validation.csv")
    assert [c["episode"] for c in checks] == [2, 5, 8]
    best_check = max(checks, key=lambda c: c["explored_m2_mean"])
    # best.pt, run again on the same validation starts, scores what its check logged.
    starts = load_start_set("map1", "validation", config.env)[:2]
    rerun = run_on_starts(QPolicy(load_policy(tmp_path / "val" / "best.pt")), "map1", starts, config.env)
    assert np.mean([r.row["explored_m2"] for r in rerun]) == pytest.approx(best_check["explored_m2_mean"])
    # The paper's pick is the same file in both runs (same weights, same rule).
    paper_pick = load_policy(tmp_path / "val" / "best_paper.pt").state_dict()
    same = load_policy(tmp_path / "paper" / "best.pt").state_dict()
    assert all(torch.equal(paper_pick[k], same[k]) for k in paper_pick)
    assert not (tmp_path / "paper" / "best_paper.pt").exists()


def test_unknown_selection_is_refused_in_one_sentence():
    with pytest.raises(ValueError, match="Unknown selection 'best'"):
        train(replace(tiny(), selection="best"), progress=False)


def test_same_seed_gives_the_same_csv_but_wall_time(tmp_path):
    torch.set_num_threads(1)
    train(tiny(), reward="curiosity", seed=3, out_dir=tmp_path / "a", progress=False)
    train(tiny(), reward="curiosity", seed=3, out_dir=tmp_path / "b", progress=False)
    train(tiny(), reward="curiosity", seed=4, out_dir=tmp_path / "c", progress=False)
    a, b, c = (strip_wall_time(tmp_path / x / "log.csv") for x in "abc")
    assert a == b
    assert a != c


class CtrlCAt:
    """A stand-in recorder that raises KeyboardInterrupt at a given episode and step."""

    def __init__(self, episode, step):
        self.at = (episode, step)

    def log_map(self, occ_map, root=""):
        pass

    def set_lidar(self, beam_angles_rad, max_range_m):
        pass

    def log_step(self, *, episode, step, **data):
        if (episode, step) == self.at:
            raise KeyboardInterrupt

    def log_episode(self, row, root=""):
        pass


def test_ctrl_c_keeps_the_log_saves_a_checkpoint_and_resume_finishes(tmp_path, capsys):
    with pytest.raises(KeyboardInterrupt):
        train(tiny(6), reward="curiosity", seed=1, out_dir=tmp_path, progress=False,
              recorder=CtrlCAt(episode=3, step=5), record_every=1)
    assert "resume=True" in capsys.readouterr().out
    kept = read_log(tmp_path / "log.csv")
    assert [r["episode"] for r in kept] == [0, 1, 2]  # finished episodes are all kept
    assert (tmp_path / "checkpoint.pt").exists()
    # A checkpoint of another run is refused, naming what differs, and nothing is lost.
    with pytest.raises(ValueError, match="its reward: 'curiosity' in the run, 'extrinsic' now"):
        train(tiny(6), reward="extrinsic", seed=1, out_dir=tmp_path, progress=False, resume=True)
    rows = train(tiny(6), reward="curiosity", seed=1, out_dir=tmp_path, progress=False, resume=True)
    assert [r["episode"] for r in rows] == [3, 4, 5]
    assert [r["episode"] for r in read_log(tmp_path / "log.csv")] == [0, 1, 2, 3, 4, 5]
    assert (tmp_path / "last.pt").exists()
    assert not (tmp_path / "checkpoint.pt").exists()  # finished: nothing left to resume


def test_existing_run_is_refused_unless_overwrite(tmp_path):
    train(tiny(2), seed=0, out_dir=tmp_path, progress=False)
    before = (tmp_path / "log.csv").read_text()
    with pytest.raises(ValueError, match="already holds a complete run"):
        train(tiny(2), seed=0, out_dir=tmp_path, progress=False)
    assert (tmp_path / "log.csv").read_text() == before  # nothing lost
    train(tiny(2), seed=1, out_dir=tmp_path, progress=False, overwrite=True)


def test_bad_arguments_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="Unknown reward 'novelty'"):
        train(tiny(), reward="novelty", out_dir=tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="episodes must be at least 1"):
        train(replace(tiny(), episodes=0), out_dir=tmp_path / "y", progress=False)
    with pytest.raises(FileNotFoundError, match="No map named 'map7'"):
        train(tiny(), map="map7", out_dir=tmp_path / "z", progress=False)
    with pytest.raises(ValueError, match="Cannot resume: .* holds no run"):
        train(tiny(), out_dir=tmp_path / "w", progress=False, resume=True)


def test_evaluate_refuses_missing_and_corrupt_policies(tmp_path):
    with pytest.raises(FileNotFoundError, match="nothing.pt"):
        evaluate(tmp_path / "nothing.pt", episodes=1)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="bad.pt"):
        evaluate(bad, episodes=1)


def test_epsilon_schedule_is_linear_then_flat():
    agent = quick().agent
    assert epsilon_at(0, agent) == agent.epsilon_start
    assert epsilon_at(agent.epsilon_decay_episodes, agent) == pytest.approx(agent.epsilon_end)
    assert epsilon_at(10 * agent.epsilon_decay_episodes, agent) == pytest.approx(agent.epsilon_end)
    half = epsilon_at(agent.epsilon_decay_episodes // 2, agent)
    assert agent.epsilon_end < half < agent.epsilon_start


def test_random_baseline_collides_within_a_few_dozen_steps_on_map1():
    rows = random_policy_baseline("map1", episodes=20, seed=0)
    mean = sum(r["steps"] for r in rows) / len(rows)
    assert 10 < mean < 120


def test_a_stored_config_reads_back_and_an_unknown_field_is_refused():
    import json

    from explore_kit.config import from_dict, paper

    stored = json.loads(json.dumps(paper().to_dict()))  # as config.json holds it
    assert from_dict(stored) == paper()
    with pytest.raises(ValueError, match="Unknown AgentConfig field 'gama'"):
        from_dict({**stored, "agent": {**stored["agent"], "gama": 0.9}})
