"""bench: rounds in turns reported as median and [min, max]; a missing module's measure reads
null with its reason; the checkpoint share is timed inside a run with a run folder."""

import math

from explore_kit.experiments import bench, bench_sim, bench_training


def test_median_and_spread_of_rounds():
    assert bench._median_spread([3.0, 1.0, 2.0, 10.0, 2.5]) == (2.5, [1.0, 10.0])
    results = {}
    bench._put(results, "x", [1.0, 3.0])
    assert results == {"x": 2.0, "x_spread": [1.0, 3.0]}


def test_a_missing_module_reads_null_with_its_reason():
    value, why = bench._external("no_such_module", "measure")
    assert value is None and "explore_kit.no_such_module.measure is not available" in why
    table = bench.format_table({"lidar_grid_vs_pybullet": None, "lidar_grid_vs_pybullet_spread": None,
                                "checkpoint_overhead_pct": 3.0,
                                "checkpoint_overhead_pct_spread": [2.0, 4.0],
                                "notes": {"lidar_grid_vs_pybullet": why}})
    assert "[2.000, 4.000]" in table and "<= 5  ok" in table
    assert f"note: lidar_grid_vs_pybullet is null: {why}" in table


def test_env_and_engine_in_turns():
    out = bench_sim.env_vs_ceiling(rounds=2, n_steps=50)
    assert len(out["ratio"]) == 2 and all(r > 0 for r in out["ratio"])
    assert math.isclose(out["ratio"][0], out["env"][0] / out["ceiling"][0])


def test_checkpoint_share_is_timed_inside_a_run_and_the_method_is_restored():
    from explore_kit.store.run_folder import RunFolder

    original = RunFolder.save_checkpoint
    ckpt = bench_training.checkpoint_overhead(episodes=4, blocks=2)
    assert RunFolder.save_checkpoint is original
    assert ckpt["episodes"] == 4 and len(ckpt["blocks_pct"]) == 2
    assert 0 < ckpt["pct"] < 100 and ckpt["ms_per_call"] > 0
