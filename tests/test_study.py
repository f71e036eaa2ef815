"""explore-kit study: sweep on Map-1's validation starts only, runs, the kit's evaluation, the table."""

import json
from dataclasses import replace

import numpy as np
import pytest

from explore_kit.cli import main
from explore_kit.config import paper, quick
from explore_kit.experiments.study import (ARMS, check_arms, check_env_steps, quick_config,
                                          study, study_config, sweep_dir, trained_env_steps,
                                          validation_score)
from explore_kit.learn.train import train


def without_wall_time(path):
    """A CSV's lines without their last column (wall_s), the one allowed to differ."""
    return [line.rsplit(",", 1)[0] for line in path.read_text().splitlines()]


def tiny():
    """A budget of 60 env steps per run, episodes of at most 30 steps, twin world."""
    base = quick_config()
    return replace(base, episodes=60, total_steps=60, validation_every=1,
                   env=replace(base.env, max_steps=30, sim="twin"),
                   agent=replace(base.agent, epsilon_decay_steps=20))


def test_the_arms_are_the_issues_six():
    assert list(ARMS) == ["extrinsic", "curiosity", "curiosity-normalised", "rnd", "icm", "coverage"]
    assert ARMS["curiosity"].curiosity == {} and ARMS["curiosity"].sweep == (10.0, 100.0, 1000.0)
    assert ARMS["rnd"].curiosity["module"] == "rnd" and ARMS["icm"].curiosity["module"] == "icm"
    assert ARMS["coverage"].scale_field == "coverage_scale"
    assert ARMS["extrinsic"].config(quick()) == quick()


def test_the_sweep_scores_only_checks_after_epsilon_decayed(tmp_path):
    (tmp_path / "validation.csv").write_text(
        "episode,explored_m2_mean,steps_mean,collisions,wall_s\n"
        "9,50.0,1,0,0\n19,10.0,1,0,0\n29,20.0,1,0,0\n")
    config = replace(quick(), agent=replace(quick().agent, epsilon_decay_episodes=20))
    assert validation_score(tmp_path, config) == (15.0, 2)
    late = replace(quick(), agent=replace(quick().agent, epsilon_decay_episodes=500))
    assert validation_score(tmp_path, late) == (20.0, 1)  # too short: its last check


def test_with_a_step_budget_the_sweep_scores_checks_made_after_epsilon_decayed_in_steps(tmp_path):
    # Checks after episodes 1, 3, 5, made after 30, 150 and 170 env steps (log.csv's steps).
    (tmp_path / "validation.csv").write_text(
        "episode,explored_m2_mean,steps_mean,collisions,wall_s\n"
        "1,50.0,1,0,0\n3,10.0,1,0,0\n5,20.0,1,0,0\n")
    (tmp_path / "log.csv").write_text("episode,steps\n0,10\n1,20\n2,100\n3,20\n4,10\n5,10\n")
    assert check_env_steps(tmp_path) == {0: 10, 1: 30, 2: 130, 3: 150, 4: 160, 5: 170}
    assert trained_env_steps(tmp_path) == 170
    # Decayed over 150 steps: the checks after 150 and 170 steps, though episode 3 < 150.
    config = replace(quick(), total_steps=170, agent=replace(quick().agent, epsilon_decay_steps=150))
    assert validation_score(tmp_path, config) == (15.0, 2)
    late = replace(config, agent=replace(config.agent, epsilon_decay_steps=171))
    assert validation_score(tmp_path, late) == (20.0, 1)  # too short: its last check


def test_a_small_study_end_to_end(tmp_path):
    out = tmp_path / "study"
    result = study(out, arms=("extrinsic", "rnd"), seeds=(0, 1), config=tiny(), sweep_seeds=(100,),
                   sweep_values=2, maps=("map2",), baselines=("reflex",), jobs=1)
    # The sweep: RND's first two values on Map-1, scored from validation.csv, never tested.
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert [(r["arm"], r["value"]) for r in rows] == [("rnd", 1.0), ("rnd", 10.0)]
    assert (out / "sweep.csv").read_text().startswith("arm,field,value,seed,validation_explored_m2")
    scores = [validation_score(sweep_dir(out, "rnd", v, 100), tiny())[0] for v in (1.0, 10.0)]
    assert result["chosen_scales"] == {"rnd": [1.0, 10.0][int(np.argmax(scores))]}
    assert not (sweep_dir(out, "rnd", 1.0, 100) / "tests").exists()
    # The runs, at the chosen scale, tested with reproduce's per-run files.
    config = json.loads((out / "runs" / "rnd_seed1" / "config.json").read_text())
    assert config["config"]["curiosity"]["scale"] == result["chosen_scales"]["rnd"]
    assert config["config"]["curiosity"]["module"] == "rnd"
    assert (out / "runs" / "rnd_seed0" / "tests" / "best_map2.csv").is_file()
    # With jobs=1, one population of all four runs; each folder is what train() alone writes.
    made_by = json.loads((out / "runs" / "rnd_seed1" / "made_by.json").read_text())
    assert made_by["population"] == ["extrinsic_seed0", "extrinsic_seed1", "rnd_seed0", "rnd_seed1"]
    alone = tmp_path / "alone"
    train(ARMS["rnd"].config(tiny(), result["chosen_scales"]["rnd"]), reward="curiosity", seed=1,
          out_dir=alone, progress=False)
    for name in ("log.csv", "validation.csv"):
        assert without_wall_time(alone / name) == without_wall_time(out / "runs" / "rnd_seed1" / name)
    assert (alone / "best.pt").read_bytes() == (out / "runs" / "rnd_seed1" / "best.pt").read_bytes()
    assert not (out / "runs" / "rnd_seed0" / "tests" / "best_paper_map2.csv").exists()  # best.pt only
    # The report: the kit's compare rows and the study's table.
    for name in ("study.md", "study.json", "study_iqm.png", "compare.md", "compare.json",
                 "coverage_map2.png", "bars_map2.png", "sweep.json"):
        assert (out / name).is_file(), name
    table = {t["arm"]: t for t in result["table"]}
    assert set(table) == {"extrinsic", "rnd"}
    low, high = table["rnd"]["iqm_ci_low"], table["rnd"]["iqm_ci_high"]
    assert low <= table["rnd"]["iqm_m2"] <= high
    poi = table["rnd"]["poi_over_extrinsic"]
    assert 0 <= poi[1] <= poi[0] <= poi[2] <= 1
    assert "poi_over_reflex" in table["rnd"] and "poi_over_reflex" in table["extrinsic"]
    made = json.loads((out / "study.json").read_text())
    assert made["command"] and len(made["commit"] or "0" * 40) == 40 and "versions" in made
    # Every run trained the same budget of env steps, whatever its episodes: study.json says so.
    assert made["env_steps"] == {f"{arm}_seed{s}": 60 for arm in ("extrinsic", "rnd") for s in (0, 1)}
    assert [r["env_steps"] for r in made["sweep"]] == [60, 60]
    episodes = [len((out / "runs" / name / "log.csv").read_text().splitlines()) - 1
                for name in made["env_steps"]]
    assert all(n >= 2 for n in episodes)
    text = (out / "study.md").read_text()
    assert "a budget of 60 env steps per run (trained: 60 env steps each)" in text
    assert "epsilon decayed over the first 20" in text and "60 episodes of" not in text
    assert "P(arm > extrinsic)" in text and "P(arm > reflex)" in text and "| rnd | scale |" in text
    # Called again, nothing is trained anew and the table is the same.
    again = study(out, arms=("extrinsic", "rnd"), seeds=(0, 1), config=tiny(), sweep_seeds=(100,),
                  sweep_values=2, maps=("map2",), baselines=("reflex",), jobs=1)
    assert again["table"] == result["table"]
    assert again["wall_s"]["total"] < result["wall_s"]["total"]


def test_bad_arms_and_seeds_are_one_sentence(capsys):
    with pytest.raises(ValueError, match=r"^Unknown study arm 'vae': use 'extrinsic', "):
        check_arms(["extrinsic", "vae"])
    with pytest.raises(ValueError, match="keep it in --arms"):
        check_arms(["rnd"])
    assert main(["study", "--arms", "rnd,icm", "--out", "unused"]) == 2
    assert "explore-kit study: The study compares every arm with 'extrinsic'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="at least 2 seeds"):
        study("unused", seeds=(0,))
    # A budget that could end before the sweep's first validation check is refused up front.
    short = replace(tiny(), total_steps=20, validation_every=2)  # one episode of 30 steps may do
    with pytest.raises(ValueError, match="a budget of 20 env steps may end after 1 episodes of 30 "
                                         "steps: give a budget of at least 60 env steps"):
        study("unused", arms=("extrinsic", "rnd"), config=short, seeds=(0, 1))


def test_the_quick_preset_is_a_few_hundred_env_steps():
    config = quick_config()
    assert 100 <= config.total_steps <= 500 and config.env.max_steps <= 60
    assert config.episodes >= config.total_steps  # an upper bound only: never reached first
    assert config.agent.epsilon_decay_steps == 0.3 * config.total_steps


def test_the_study_preset_is_the_papers_but_a_budget_of_env_steps():
    config, paper_config = study_config(), paper()
    assert (config.total_steps, config.agent.epsilon_decay_steps, config.validation_every,
            config.eval_episodes) == (20_000, 6_000, 20, 20)
    # episodes only bounds a run: every episode takes a step, so none stops short of the budget.
    assert config.episodes >= config.total_steps
    # Everything else is the paper's: the same nets, memory, rewards, env and validation starts.
    assert replace(config, episodes=paper_config.episodes, total_steps=None,
                   validation_every=paper_config.validation_every,
                   eval_episodes=paper_config.eval_episodes,
                   agent=replace(config.agent, epsilon_decay_steps=None)) == paper_config
