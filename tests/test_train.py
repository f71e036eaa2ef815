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


# --- a step budget (TrainConfig.total_steps, issue 21) ------------------------------------------


def budget(total_steps=150, episodes=200, **agent):
    """A step budget in the twin world: episodes of at most 40 steps, epsilon over 60 steps."""
    config = quick()
    return replace(config, episodes=episodes, total_steps=total_steps, eval_episodes=2,
                   env=EnvConfig(sim="twin", max_steps=40), validation_every=2, validation_starts=1,
                   agent=replace(config.agent, epsilon_decay_steps=60, **agent))


def test_a_step_budget_ends_every_run_with_exactly_its_env_steps(tmp_path):
    # Two rewards and seeds whose episodes end at different lengths: the runs play different
    # numbers of episodes, and each ends with exactly the budget, its last episode cut there.
    counts = []
    for reward, seed in (("extrinsic", 0), ("curiosity", 3)):
        out = tmp_path / f"{reward}{seed}"
        rows = train(budget(), reward=reward, seed=seed, out_dir=out, progress=False)
        logged = read_log(out / "log.csv")
        assert sum(r["steps"] for r in logged) == 150 == sum(r["steps"] for r in rows)
        assert all(1 <= r["steps"] <= 40 for r in logged)
        counts.append((len(logged), [r["steps"] for r in logged]))
    assert counts[0][0] != counts[1][0], counts  # unequal episodes, equal steps
    # The cut: a budget that ends inside an episode truncates it there, without a collision.
    whole = train(budget(total_steps=1000, episodes=6), reward="extrinsic", seed=0, progress=False)
    first = [r["steps"] for r in whole]
    assert len(first) == 6 and sum(first) < 1000  # episodes bounds the run: 6 at most
    cut_at = first[0] + first[1] - 1 if first[1] > 1 else first[0] + 1
    cut = train(budget(total_steps=cut_at, episodes=6), reward="extrinsic", seed=0, progress=False)
    assert [r["steps"] for r in cut] == [first[0], cut_at - first[0]]
    assert cut[1]["steps"] < first[1] and not cut[1]["collided"] and cut[0] == {
        **whole[0], "wall_s": cut[0]["wall_s"]}


def test_with_a_step_budget_epsilon_falls_with_every_env_step(monkeypatch):
    from explore_kit.learn.agent import DDQNAgent
    from explore_kit.learn.train import epsilon_at_step

    used = []
    act = DDQNAgent.act
    monkeypatch.setattr(DDQNAgent, "act", lambda self, obs, epsilon, rng: (
        used.append(epsilon), act(self, obs, epsilon, rng))[1])
    config = budget(total_steps=100)
    rows = train(config, reward="extrinsic", seed=1, progress=False)
    assert len(used) == 100 and len(rows) > 1
    assert used == [epsilon_at_step(t, config.agent) for t in range(100)]
    assert used[0] == 1.0 and used[30] == pytest.approx(1.0 - 0.5 * 0.95) and used[60:] == pytest.approx([0.05] * 40)
    # log.csv's epsilon: that of each episode's first step, whatever the episodes' lengths.
    starts = np.cumsum([0] + [r["steps"] for r in rows[:-1]])
    assert [r["epsilon"] for r in rows] == [epsilon_at_step(int(t), config.agent) for t in starts]
    # Without epsilon_decay_steps the episode schedule is kept, one epsilon per episode.
    used.clear()
    plain = replace(config, agent=replace(config.agent, epsilon_decay_steps=None))
    rows = train(plain, reward="extrinsic", seed=1, progress=False)
    assert [r["epsilon"] for r in rows] == [epsilon_at(e, plain.agent) for e in range(len(rows))]
    assert used == [epsilon_at(e, plain.agent) for e, r in enumerate(rows) for _ in range(r["steps"])]


def test_a_run_cut_mid_budget_resumes_to_the_uninterrupted_run(tmp_path, capsys):
    config = budget(total_steps=160)
    whole = tmp_path / "whole"
    train(config, reward="curiosity", seed=2, out_dir=whole, progress=False)
    cut = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):  # mid-episode 3, after 3 episodes' steps
        train(config, reward="curiosity", seed=2, out_dir=cut, progress=False,
              recorder=CtrlCAt(episode=3, step=2), record_every=1)
    assert "resume=True" in capsys.readouterr().out
    kept = read_log(cut / "log.csv")
    assert len(kept) == 3 and sum(r["steps"] for r in kept) < 160
    rows = train(config, reward="curiosity", seed=2, out_dir=cut, progress=False, resume=True)
    assert rows[0]["episode"] == 3
    for name in ("log.csv", "validation.csv"):
        assert strip_wall_time(cut / name) == strip_wall_time(whole / name), name
    for name in ("best.pt", "best_paper.pt", "last.pt"):
        assert (cut / name).read_bytes() == (whole / name).read_bytes(), name
    assert sum(r["steps"] for r in read_log(cut / "log.csv")) == 160
    assert not (cut / "checkpoint.pt").exists()


def test_the_progress_bar_counts_the_step_budget(capsys):
    train(budget(total_steps=90), reward="extrinsic", seed=0, progress=True)
    err = capsys.readouterr().err
    assert "90/90" in err and "step" in err


@pytest.mark.parametrize("value", [0, -5, 2.5, True])
def test_a_bad_step_budget_is_one_sentence_naming_the_field(value):
    from explore_kit.config import AgentConfig, TrainConfig

    with pytest.raises(ValueError, match=r"^TrainConfig.total_steps must be None or a whole number "
                                         r"of env steps of at least 1, got .*\.$"):
        replace(quick(), total_steps=value)
    if value != 0:  # 0 decay steps is allowed: epsilon_end from the first step
        with pytest.raises(ValueError, match=r"^AgentConfig.epsilon_decay_steps must be None or a "
                                             r"whole number of env steps of at least 0, got "):
            AgentConfig(epsilon_decay_steps=value)
    assert TrainConfig(total_steps=1).total_steps == 1
    assert AgentConfig(epsilon_decay_steps=0).epsilon_decay_steps == 0
