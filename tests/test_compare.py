"""explore-kit compare: the same fixed starts for every policy, intervals, bad input refused."""

import json
from dataclasses import replace

import numpy as np
import pytest

from explore_kit.cli import main
from explore_kit.evaluate.compare import expand_policies, paired_comparison, verdict
from explore_kit.experiments.comparison import compare
from explore_kit.config import EnvConfig, quick
from explore_kit.learn.train import train

SHORT = EnvConfig(max_steps=30)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A folder of two tiny training runs, one per reward."""
    root = tmp_path_factory.mktemp("runs")
    config = replace(quick(), episodes=2, env=SHORT)
    for reward in ("extrinsic", "curiosity"):
        train(config, reward=reward, seed=0, out_dir=root / f"{reward}_seed0", progress=False)
    return root


def test_compare_writes_table_csv_json_and_figures(tmp_path, runs):
    out = tmp_path / "cmp"
    result = compare(["spin", "reflex", str(runs)], ["map2"], episodes=3, out_dir=out, config=SHORT,
                     jobs=1, progress=False)
    for name in ("compare.md", "compare.csv", "compare.json", "coverage_map2.png", "bars_map2.png"):
        assert (out / name).is_file(), name
    saved = json.loads((out / "compare.json").read_text())
    assert saved["maps"][0]["reachable_m2"] > 0
    rows = {r["policy"]: r for r in saved["rows"]}
    assert set(rows) == {"spin", "reflex", "extrinsic", "curiosity"}
    for r in rows.values():
        assert {"map", "policy", "episodes", "steps_mean", "collisions", "explored_m2_mean",
                "explored_m2_ci_low", "explored_m2_ci_high", "explored_frac_mean"} <= set(r)
        assert r["episodes"] == 3
        assert r["explored_m2_ci_low"] <= r["explored_m2_mean"] <= r["explored_m2_ci_high"]
    assert rows["spin"]["collisions"] == 0 and rows["spin"]["steps_mean"] == 30
    # Each learned policy is compared with every other; two baselines are not.
    pairs = {(c["a"], c["b"]) for c in saved["comparisons"]}
    assert ("curiosity", "extrinsic") in pairs or ("extrinsic", "curiosity") in pairs
    assert not any({a, b} == {"spin", "reflex"} for a, b in pairs)
    assert result == saved


def test_same_episodes_whatever_the_split_over_processes(tmp_path):
    one = compare(["random", "reflex"], ["map2"], episodes=12, config=SHORT, jobs=1, progress=False)
    two = compare(["random", "reflex"], ["map2"], episodes=12, config=SHORT, jobs=2, progress=False)
    assert one["rows"] == two["rows"]


def test_verdict_says_not_decided_when_the_interval_holds_zero():
    row = {"a": "x", "b": "y", "diff_m2": 1.0, "diff_ci_low": -0.5, "diff_ci_high": 2.0, "decided": False}
    assert verdict(row) == "not decided"
    assert verdict({**row, "diff_ci_low": 0.2, "decided": True}) == "x explores more"
    assert verdict({**row, "diff_m2": -1.0, "diff_ci_high": -0.2, "decided": True}) == "y explores more"


@pytest.mark.parametrize("args, message", [
    (["--policies", "spinner"], "Unknown policy 'spinner'"),
    (["--policies", "nothing.pt"], "does not exist"),
    (["--policies", "spin", "--episodes", "0"], "must be at least 1"),
    (["--policies", "spin", "--episodes", "51"], "between 1 and 50"),
    (["--policies", "spin", "--maps", "map9"], "No map named 'map9'"),
])
def test_bad_input_is_one_sentence_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "out"
    try:
        code = main(["compare", *args, "--out", str(out), "--jobs", "1"])
    except SystemExit as stop:  # argparse's own checks exit
        code = stop.code
    assert code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_policy_of_another_size_and_a_foreign_start_set_are_refused(tmp_path):
    import torch

    from explore_kit.learn.nets import QNetwork

    wrong = tmp_path / "wrong.pt"
    torch.save(QNetwork(100, 3, (8,), torch.Generator()).state_dict(), wrong)
    with pytest.raises(ValueError, match="maps 100 inputs to 3 actions"):
        expand_policies([str(wrong)])
    # A map whose start set was made for another grid.
    from explore_kit.world.maps import resolve_map_path

    text = resolve_map_path("map1").read_text()
    (tmp_path / "m.yaml").write_text(text)
    (tmp_path / "m.starts.csv").write_text(resolve_map_path("map2").with_name("map2.starts.csv").read_text())
    with pytest.raises(ValueError, match="made for another map"):
        compare(["spin"], [str(tmp_path / "m.yaml")], episodes=2, config=SHORT, jobs=1, progress=False)


def test_fewer_than_ten_paired_starts_are_too_few_to_decide_and_ten_can_decide():
    rng = np.random.default_rng(1)
    better = rng.uniform(1.0, 3.0, size=50)        # a 1 to 3 m² lead at every start
    three = paired_comparison(better[:3], np.zeros(3), "x", "y")
    assert three["diff_ci_low"] > 0                 # the interval alone would decide
    assert not three["decided"] and three["paired_samples"] == 3
    assert verdict(three) == "too few to decide (n = 3 paired samples; 10 needed)"
    ten = paired_comparison(better[:10], np.zeros(10), "x", "y")
    assert ten["decided"] and verdict(ten) == "x explores more"
    # Seeds do not count as starts: 10 runs on 3 starts are still 3 paired starts.
    runs = paired_comparison(np.tile(better[:3], (10, 1)), np.zeros((1, 3)), "x", "y")
    assert runs["paired_samples"] == 3 and not runs["decided"]
    # Noise from 50 starts: enough starts, and the interval holds 0.
    noise = paired_comparison(rng.normal(0, 1, 50), rng.normal(0, 1, 50), "x", "y")
    assert verdict(noise) == "not decided"
    with pytest.raises(ValueError, match="same starts"):
        paired_comparison(better[:3], np.zeros(4))


def test_compare_on_three_starts_names_no_winner(tmp_path, runs):
    result = compare(["spin", "reflex", str(runs)], ["map2"], episodes=3, config=SHORT, jobs=1,
                     progress=False)
    assert result["comparisons"]
    for c in result["comparisons"]:
        assert c["paired_samples"] == 3 and not c["decided"] and not c["decided_alone"]
        assert verdict(c).startswith("too few to decide (n = 3")


def test_a_verdict_the_interval_alone_decides_can_be_undone_by_holm_over_the_map():
    row = {"a": "x", "b": "y", "diff_m2": 1.0, "diff_ci_low": 0.2, "diff_ci_high": 2.0,
           "decided_alone": True, "decided": False}
    assert verdict(row) == "not decided after Holm"


TINY_MAZE = """name: tiny maze
resolution: 0.25
start: [1.0, 1.0, 0.0]
grid: |
  ##########
  ##########
  ##......##
  ##......##
  ##......##
  ##......##
  ##......##
  ##......##
  ##########
  ##########
"""


def test_a_small_map_gets_the_starts_it_has_room_for_and_compare_runs_them(write_map, tmp_path, capsys):
    path = write_map(TINY_MAZE, "tiny.yaml")
    out = tmp_path / "cmp"
    assert main(["compare", "--policies", "spin", "--maps", str(path), "--episodes", "20",
                 "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "made one of 4 poses (it has room for only 4 of the 50 asked)" in err
    assert "has room for 4 fixed starts, not 20: every policy runs those 4 there" in err
    rows = json.loads((out / "compare.json").read_text())["rows"]
    assert [r["episodes"] for r in rows] == [4]


def test_make_start_set_asked_for_more_than_a_map_has_room_for_says_how_many_or_gives_them(write_map):
    from explore_kit.world.maps import load_map
    from explore_kit.world.starts import make_start_set

    occ = load_map(write_map(TINY_MAZE, "tiny.yaml"))
    with pytest.raises(ValueError, match="has room for only 4 start poses"):
        make_start_set(occ, 50, 1, 0.45)
    assert make_start_set(occ, 50, 1, 0.45, at_most=True).shape == (4, 3)


def test_a_folder_of_maps_stands_for_its_map_files(tmp_path):
    from explore_kit.evaluate.compare import expand_maps

    (tmp_path / "b.yaml").write_text(""), (tmp_path / "a.yaml").write_text(""), (tmp_path / "x.csv").write_text("")
    assert expand_maps(["map2", str(tmp_path)]) == ["map2", str(tmp_path / "a.yaml"), str(tmp_path / "b.yaml")]
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="holds no map files"):
        expand_maps([str(tmp_path / "empty")])
