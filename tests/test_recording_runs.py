"""Recordings made by the trainer and the evaluator themselves (not by a hand-written loop)."""

from dataclasses import replace

from explore_kit.config import EnvConfig, quick
from explore_kit.show.recording import Recorder, read_recording, recording_properties, roots_in
from explore_kit.learn.train import evaluate, train
from test_recording import DESIGN_ENTITIES, rows, verify
from test_recording import every_written_recording_passes_rerun_verify  # noqa: F401 (autouse)


def tiny():
    return replace(quick(), episodes=4, env=EnvConfig(max_steps=30))


def test_quick_train_recording(tmp_path):
    path = tmp_path / "train.rrd"
    with Recorder(path, properties={"map": "map1", "reward": "curiosity", "seed": 0}) as rec:
        history = train(tiny(), reward="curiosity", seed=0, out_dir=tmp_path / "run",
                        recorder=rec, record_every=2, progress=False)
    verify(path)
    store = read_recording(path)
    schema = store.schema()
    assert set(DESIGN_ENTITIES) <= set(schema.entity_paths())
    assert {"episode", "step"} <= {c.name for c in schema.index_columns()}
    # Per-step data for episodes 0 and 2 only (record_every=2): their steps plus each reset.
    logged = sum(history[e]["steps"] + 1 for e in (0, 2))
    assert len(rows(store, "/world/robot/scan")) == logged
    assert len(rows(store, "/curves/steps")) == len(history)  # curves every episode
    assert recording_properties(path)["reward"] == "curiosity"


def test_evaluate_recording_of_two_policies_side_by_side(tmp_path):
    train(tiny(), reward="extrinsic", seed=1, out_dir=tmp_path / "run", progress=False)
    path = tmp_path / "test.rrd"
    with Recorder(path, properties={"map": "map2", "seed": 1}, blueprint="side_by_side") as rec:
        counts = {}
        for root in ("curiosity", "extrinsic"):  # the same policy twice is enough here
            result = evaluate(tmp_path / "run" / "best.pt", map="map2", episodes=2, seed=1,
                              config=tiny(), recorder=rec, root=root)
            counts[root] = sum(r["steps"] + 1 for r in result)
    verify(path)
    store = read_recording(path)
    assert set(roots_in(path)) >= {"curiosity", "extrinsic"}
    for root, logged in counts.items():
        assert len(rows(store, f"/{root}/world/robot/scan")) == logged
        assert f"/{root}/world/map" in store.schema().entity_paths()
