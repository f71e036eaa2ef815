"""bench: the twin's keys (measure_twin_speed through the bench's _external) and their targets."""

from explore_kit.experiments import bench


def test_the_twin_keys_their_targets_and_the_table():
    twin, why = bench._external("world.twin", "measure_twin_speed", map_name="map1", n_robots=8,
                                twin_steps=20, pybullet_steps=20, rounds=1)
    assert why is None and twin["twin_steps_per_s_per_core"] > 0 and twin["twin_vs_pybullet"] > 0
    assert bench.TARGETS["twin_steps_per_s_per_core"] == (">=", 50_000)
    assert bench.TARGETS["twin_vs_pybullet"] == (">=", 40)
    table = bench.format_table({"env_steps_per_s": 1500.0, "twin_steps_per_s_per_core": 60_000.0,
                                "twin_vs_pybullet": 30.0, "twin": twin})
    assert ">= 50000  ok" in table and ">= 40  MISSED" in table and "env_steps_per_s" in table
    assert "n_robots" not in table  # the twin's detail dict is in the JSON, not the table
