"""explore-kit study: sweep on Map-1's validation starts only, runs, the kit's evaluation, the table."""

import json
from dataclasses import replace

import numpy as np
import pytest

from explore_kit.cli import main
from explore_kit.config import paper, quick
from explore_kit.experiments.study import (ARMS, check_arms, quick_config, study, study_config, sweep_dir,
                               validation_score)
from explore_kit.learn.train import train


def without_wall_time(path):
    """A CSV's lines without their last column (wall_s), the one allowed to differ."""
    return [line.rsplit(",", 1)[0] for line in path.read_text().splitlines()]


def tiny():
    base = quick_config()
    return replace(base, episodes=2, env=replace(base.env, max_steps=30), validation_every=1,
                   agent=replace(base.agent, epsilon_decay_episodes=1))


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
    text = (out / "study.md").read_text()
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


def test_the_quick_preset_is_a_few_short_episodes():
    config = quick_config()
    assert config.episodes <= 5 and config.env.max_steps <= 60
    assert config.agent.epsilon_decay_episodes < config.episodes


def test_the_study_preset_is_the_papers_but_shorter():
    config, paper_config = study_config(), paper()
    assert (config.episodes, config.agent.epsilon_decay_episodes, config.validation_every,
            config.eval_episodes) == (200, 100, 20, 20)
    # Everything else is the paper's: the same nets, memory, rewards, env and validation starts.
    assert replace(config, episodes=paper_config.episodes, validation_every=paper_config.validation_every,
                   eval_episodes=paper_config.eval_episodes, agent=replace(config.agent, epsilon_decay_episodes=300)) == paper_config
    # The sweep scores six checks made after epsilon decayed: episodes 99, 119, ..., 199.
    checks = range(config.validation_every - 1, config.episodes, config.validation_every)
    assert [e for e in checks if e + 1 >= config.agent.epsilon_decay_episodes] == list(range(99, 200, 20))
