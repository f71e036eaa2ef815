"""The paper's test (`train.evaluate`, rows named as in the training log: coverage_m2, coverage)
and the kit's (`protocol.run_on_starts`: explored_m2, explored_frac) play the same episodes
through one runner, `world.episodes.run_test_episode`: same steps, collisions, areas, returns,
and the same steps in a recording."""

from dataclasses import replace

import pytest

from explore_kit.config import quick
from explore_kit.evaluate.baselines import RandomPolicy, ReflexPolicy
from explore_kit.evaluate.protocol import run_on_starts
from explore_kit.learn.train import evaluate
from explore_kit.show.recording import Recorder, read_recording
from explore_kit.world.starts import load_start_set
from test_recording import rows

CONFIG = replace(quick(), env=replace(quick().env, max_steps=60))


@pytest.mark.parametrize("make_policy", [ReflexPolicy, RandomPolicy])
def test_the_papers_test_and_the_kits_measure_the_same_episodes(make_policy):
    paper = evaluate(make_policy(), map="map2", episodes=3, seed=5, config=CONFIG)
    starts = load_start_set("map2", "test", CONFIG.env)[:3]
    kit = run_on_starts(make_policy(), "map2", starts, CONFIG.env, seed=5)
    for row, result in zip(paper, kit, strict=True):
        assert row["steps"] == result.row["steps"]
        assert row["collided"] == result.row["collided"]
        assert row["coverage_m2"] == result.row["explored_m2"]
        assert row["coverage"] == result.row["explored_frac"]
        assert row["return_extrinsic"] == pytest.approx(result.return_extrinsic, abs=1e-9)


def test_both_runners_record_every_step(tmp_path):
    starts = load_start_set("map2", "test", CONFIG.env)[:2]
    with Recorder(tmp_path / "both.rrd", blueprint="side_by_side") as recorder:
        paper = evaluate(ReflexPolicy(), map="map2", episodes=2, config=CONFIG, recorder=recorder,
                         root="curiosity")
        kit = run_on_starts(ReflexPolicy(), "map2", starts, CONFIG.env, recorder=recorder, root="extrinsic")
    store = read_recording(tmp_path / "both.rrd")
    assert sum(r["steps"] + 1 for r in paper) == sum(r.row["steps"] + 1 for r in kit)
    assert (len(rows(store, "/curiosity/world/robot/scan")) == len(rows(store, "/extrinsic/world/robot/scan"))
            == sum(r.row["steps"] + 1 for r in kit))
    assert "/extrinsic/world/map" in store.schema().entity_paths()
