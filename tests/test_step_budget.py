"""step_budget: the coverage ceiling within the path an episode can drive."""

import numpy as np
import pytest

from explore_kit.world import reachable as rc
from explore_kit.world import step_budget as sb


def test_the_drive_budget_is_max_steps_at_full_speed():
    from explore_kit.config import EnvConfig

    assert sb.drive_budget_m() == pytest.approx(400 * 0.1 * 5.0 * 0.0975)   # 19.5 m
    assert sb.drive_budget_m(EnvConfig(max_steps=40)) == pytest.approx(1.95)


def test_within_path_length_counts_steps_and_diagonals_and_stops_at_walls():
    corridor = np.ones((1, 20), dtype=bool)
    assert sb.within_path_length(corridor, (0, 0), 5.0).sum() == 6          # cells 0 to 5
    square = np.ones((5, 5), dtype=bool)
    near = sb.within_path_length(square, (0, 0), 1.5)
    assert near[1, 1] and not near[2, 2]                                     # sqrt(2) <= 1.5 < 2 sqrt(2)
    walled = corridor.copy()
    walled[0, 3] = False
    assert sb.within_path_length(walled, (0, 0), 50.0).sum() == 3            # a wall ends the path
    assert not sb.within_path_length(walled, (0, 3), 50.0).any()             # a start in a wall: nothing


def test_the_budget_bound_binds_only_when_the_episode_is_short():
    from explore_kit.config import EnvConfig

    full = sb.budget_bound("map2")
    turning = rc.coverage_bound("map2")["visible_turning_m2_mean"]
    assert full["drive_budget_m"] == pytest.approx(19.5)
    assert full["budget_m2_mean"] == pytest.approx(turning, abs=0.01)     # 19.5 m reach every part of map2
    short = sb.budget_bound("map2", EnvConfig(max_steps=40))               # 1.95 m of driving
    assert short["budget_m2_max"] < full["budget_m2_min"]
    assert len(short["per_start_m2"]) == len(full["per_start_m2"]) == 50
