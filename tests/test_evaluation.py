"""Fixed start sets and the metrics of a test episode."""

import math
import shutil

import numpy as np
import pytest

from explore_kit.evaluate.baselines import SpinPolicy
from explore_kit.config import EnvConfig
from explore_kit.evaluate.protocol import run_on_starts
from explore_kit.world.episodes import MILESTONES
from explore_kit.world.starts import (AHEAD_CLEAR_M, START_SET_SEEDS, free_distance_m, load_start_set,
                                      make_start_set, start_set_path)
from explore_kit.world.maps import builtin_map_names, load_map, resolve_map_path


@pytest.mark.parametrize("name", builtin_map_names())
def test_stored_start_sets_are_what_the_documented_function_makes(name):
    """A stored set never changes silently: it is exactly make_start_set(map, seed)."""
    config = EnvConfig()
    stored = load_start_set(name)
    made = make_start_set(load_map(name), len(stored), START_SET_SEEDS["test"], config.start_clearance_m)
    np.testing.assert_allclose(stored, made, atol=1e-6)
    assert len(stored) == 50


def test_starts_are_clear_face_free_space_and_differ_from_validation():
    occ = load_map("map1")
    test, val = load_start_set("map1"), load_start_set("map1", "validation")
    assert len(val) == 10
    clear = occ.clear_cells(EnvConfig().start_clearance_m)
    for x, y, heading in np.vstack([test, val]):
        row, col = occ.world_to_cell(x, y)
        assert clear[row, col]
        assert free_distance_m(occ, x, y, heading, AHEAD_CLEAR_M) >= AHEAD_CLEAR_M
    assert not any(np.allclose(v, t) for v in val for t in test)


def test_free_distance_stops_at_the_first_wall():
    from conftest import square_room

    room = square_room(inner_cells=8)  # free from 0.25 to 2.25 m
    assert free_distance_m(room, 1.0, 1.0, 0.0, 5.0) == pytest.approx(1.25, abs=0.07)
    assert free_distance_m(room, 1.0, 1.0, math.pi / 2, 0.5) == 0.5


def test_a_map_given_as_a_path_gets_a_set_on_first_use_with_a_message(tmp_path, capsys):
    path = tmp_path / "mine.yaml"
    shutil.copy(resolve_map_path("map1"), path)
    starts = load_start_set(path)
    assert "had no test start set" in capsys.readouterr().err
    assert start_set_path(path).is_file() and len(starts) == 50
    np.testing.assert_allclose(load_start_set(path), starts)
    assert capsys.readouterr().err == ""  # read back, not made again


def test_a_start_set_of_another_map_or_with_a_pose_in_a_wall_is_refused(tmp_path):
    path = tmp_path / "mine.yaml"
    shutil.copy(resolve_map_path("map1"), path)
    shutil.copy(start_set_path("map2"), start_set_path(path))
    with pytest.raises(ValueError, match="made for another map"):
        load_start_set(path)
    load_start_set("map1")  # its own file
    text = start_set_path("map1").read_text().splitlines()
    text[2] = "0.100000,0.100000,0.000000"  # the corner wall
    start_set_path(path).write_text("\n".join(text) + "\n")
    with pytest.raises(ValueError, match="pose 0 .* is not a free cell"):
        load_start_set(path)


def test_episode_metrics_hold_their_last_value_after_the_end():
    config = EnvConfig(max_steps=60)
    result = run_on_starts(SpinPolicy(), "map2", load_start_set("map2")[:1], config)[0]
    row, curve = result.row, result.curve_m2
    assert row["steps"] == 60 and not row["collided"] and curve.shape == (61,)
    assert np.all(np.diff(curve) >= 0) and curve[-1] == pytest.approx(row["explored_m2"])
    assert row["explored_m2_at_50"] == pytest.approx(curve[50])
    for m in MILESTONES[1:]:  # past the end of a 60-step episode: its last value
        assert row[f"explored_m2_at_{m}"] == pytest.approx(curve[60])
    assert row["explored_frac"] == pytest.approx(row["explored_m2"] / load_map("map2").free_area_m2)
