"""EnvConfig.sim: the world is part of the config and flows through every protocol.

A run trains in config.env.sim ("pybullet", the default where it imports, or "twin", the numba
twin: the default elsewhere) and is tested in the world its test config names; the CLI's --sim (train,
evaluate, compare) and reproduce's --train-sim / --test-sim reach the envs; reproduce trains in
the twin and tests in pybullet unless told. results/ was trained in the twin (its config.json
files say so); results/trained_in_pybullet's have no sim field and read as pybullet.
"""

import json
import warnings
from dataclasses import replace
from pathlib import Path

import pytest

from explore_kit import config as config_module
from explore_kit.cli import main, with_sim as _with_sim
from explore_kit.config import EnvConfig, from_dict, from_environment, paper, quick
from explore_kit.learn.episode import make_env
from explore_kit.learn.train import evaluate, train
from explore_kit.world import sim as sim_module
from explore_kit.world.env import ExploreEnv

RESULTS_DIR = Path(__file__).resolve().parents[1] / "results"


def tiny(sim="pybullet", episodes=3):
    config = quick()
    return replace(config, episodes=episodes, eval_episodes=2, validation_every=2,
                   validation_starts=2, env=EnvConfig(max_steps=30, sim=sim))


def strip_wall_time(path):
    return [line.rsplit(",", 1)[0] for line in path.read_text().splitlines()]


@pytest.fixture
def worlds(monkeypatch):
    """Every ExploreEnv made while the test runs, as (map name, env.sim)."""
    made = []
    init = ExploreEnv.__init__

    def spy(self, *args, **kwargs):
        init(self, *args, **kwargs)
        made.append((self.map.name, self.sim))

    monkeypatch.setattr(ExploreEnv, "__init__", spy)
    return made


def test_the_default_world_is_pybullet_and_results_configs_read_as_paper_in_their_world():
    assert paper().env.sim == quick().env.sim == EnvConfig().sim == "pybullet"
    stored = json.loads(json.dumps(paper().to_dict()))
    assert stored["env"]["sim"] == "pybullet"  # recorded in config.json like any field
    assert from_dict(stored) == paper()
    in_twin = replace(paper(), env=replace(paper().env, sim="twin"))
    files = sorted(RESULTS_DIR.glob("*_seed*/config.json"))
    assert files, "results/ holds its runs"
    for file in files:  # results/: trained in the twin, which config.json says
        assert from_dict(json.loads(file.read_text())["config"]) == in_twin, file
    assert from_dict(json.loads((RESULTS_DIR / "manifest.json").read_text())["config"]) == in_twin
    old = sorted((RESULTS_DIR / "trained_in_pybullet").glob("*_seed*/config.json"))
    assert len(old) == 20
    for file in old:  # written before the field existed: read as pybullet
        values = json.loads(file.read_text())["config"]
        assert "sim" not in values["env"] and from_dict(values) == paper(), file


def test_an_unknown_world_is_refused_in_one_sentence():
    with pytest.raises(ValueError, match=r"^Unknown sim 'bullet': use 'pybullet' or 'twin'\.$"):
        EnvConfig(sim="bullet")
    with pytest.raises(ValueError, match="Unknown sim"):
        from_dict({**paper().to_dict(), "env": {**paper().to_dict()["env"], "sim": "mujoco"}})


def test_the_env_runs_in_the_configs_world_unless_told_otherwise():
    env = ExploreEnv("map1", EnvConfig(sim="twin"))
    assert env.sim == env.config.sim == "twin"
    env.close()
    env = ExploreEnv("map1", EnvConfig(sim="twin"), sim="pybullet")  # the argument wins
    assert env.sim == env.config.sim == "pybullet"
    env.close()
    env = make_env("map1", tiny("twin"))
    assert env.sim == "twin" and env.config.random_start
    env.close()


def test_a_tiny_twin_run_writes_its_folder_and_is_deterministic(tmp_path):
    folders = [tmp_path / "a", tmp_path / "b"]
    for folder in folders:
        rows = train(tiny("twin"), reward="curiosity", seed=3, out_dir=folder, progress=False)
        assert len(rows) == 3
    a, b = folders
    for name in ("log.csv", "validation.csv", "best.pt", "last.pt", "config.json"):
        assert (a / name).is_file(), name
    stored = json.loads((a / "config.json").read_text())
    assert stored["config"]["env"]["sim"] == "twin"
    assert from_dict(stored["config"]) == tiny("twin")
    assert strip_wall_time(a / "log.csv") == strip_wall_time(b / "log.csv")
    assert strip_wall_time(a / "validation.csv") == strip_wall_time(b / "validation.csv")
    for name in ("best.pt", "last.pt", "best_paper.pt"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_a_twin_trained_policy_is_tested_in_pybullet(tmp_path, worlds):
    train(tiny("twin", episodes=2), reward="extrinsic", seed=0, out_dir=tmp_path, progress=False)
    assert {sim for _, sim in worlds} == {"twin"}  # training and its validation
    worlds.clear()
    rows = evaluate(tmp_path / "best.pt", map="map2", episodes=2, config=tiny("pybullet"))
    assert len(rows) == 2 and all(r["steps"] >= 1 for r in rows)
    assert worlds == [("Map-2", "pybullet")]


def test_without_pybullet_a_run_is_refused_and_the_default_config_picks_the_twin(monkeypatch):
    monkeypatch.setattr(sim_module, "p", None)  # has_pybullet() False, require_pybullet refuses
    monkeypatch.setattr(config_module, "pybullet_imports", lambda: False)
    monkeypatch.setattr(config_module, "_fallback_said", False)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        assert EnvConfig().sim == "twin" and paper().env.sim == quick().env.sim == "twin"
        with pytest.raises(ImportError, match="pybullet is not installed"):
            make_env("map1", tiny("pybullet"))  # the config says pybullet: no silent twin
        assert from_environment().env.sim == "twin"
        assert _with_sim(paper(), None).env.sim == "twin"
        env = ExploreEnv("map1")  # an env given no sim: the twin too
        assert env.sim == env.config.sim == "twin"
        env.close()
    assert [str(w.message) for w in said] == [config_module.TWIN_FALLBACK]  # said once
    assert _with_sim(paper(), "twin").env.sim == "twin"


def test_cli_train_and_evaluate_take_sim(tmp_path, worlds, capsys):
    out = tmp_path / "run"
    assert main(["train", "--quick", "--episodes", "2", "--sim", "twin", "--out", str(out)]) == 0
    assert json.loads((out / "config.json").read_text())["config"]["env"]["sim"] == "twin"
    assert {sim for _, sim in worlds} == {"twin"}
    worlds.clear()
    assert main(["evaluate", "--policy", str(out / "best.pt"), "--map", "map2", "--episodes", "1",
                 "--quick", "--sim", "pybullet"]) == 0
    assert worlds == [("Map-2", "pybullet")]
    worlds.clear()
    assert main(["evaluate", "--policy", str(out / "best.pt"), "--map", "map2", "--episodes", "1",
                 "--quick", "--sim", "twin"]) == 0
    assert worlds == [("Map-2", "twin")]
    with pytest.raises(SystemExit):
        main(["train", "--sim", "mujoco", "--out", str(tmp_path / "x")])
    assert "invalid choice: 'mujoco'" in capsys.readouterr().err


def test_cli_compare_takes_sim(tmp_path, worlds):
    assert main(["compare", "--policies", "spin", "--maps", "map2", "--episodes", "2", "--quick",
                 "--jobs", "1", "--sim", "twin"]) == 0
    assert worlds and {sim for _, sim in worlds} == {"twin"}


def test_cli_reproduce_trains_in_the_twin_and_tests_in_pybullet_by_default(tmp_path, worlds):
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--episodes", "2", "--seeds", "0", "--jobs", "1",
                 "--maps", "map2", "--baselines", "spin", "--no-rrd", "--out", str(out)]) == 0
    assert {sim for name, sim in worlds if name == "Map-1"} == {"twin"}
    assert {sim for name, sim in worlds if name == "Map-2"} == {"pybullet"}
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["env"]["sim"] == "twin" and manifest["test_sim"] == "pybullet"


def test_cli_reproduce_trains_in_the_twin_and_tests_in_pybullet(tmp_path, worlds):
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--episodes", "2", "--seeds", "0", "--jobs", "1",
                 "--maps", "map2", "--baselines", "spin", "--no-rrd", "--out", str(out),
                 "--train-sim", "twin", "--test-sim", "pybullet"]) == 0
    assert {sim for name, sim in worlds if name == "Map-1"} == {"twin"}  # training, validation
    assert {sim for name, sim in worlds if name == "Map-2"} == {"pybullet"}  # every test
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["config"]["env"]["sim"] == "twin" and manifest["test_sim"] == "pybullet"
    for reward in ("curiosity", "extrinsic"):
        stored = json.loads((out / f"{reward}_seed0" / "config.json").read_text())
        assert stored["config"]["env"]["sim"] == "twin"
