import math

import numpy as np
import pytest

from explore_kit.config import EnvConfig
from explore_kit.world.sim import LEFT, RIGHT, FORWARD, World, wheel_velocities
from conftest import square_room


@pytest.fixture
def room_world():
    world = World(square_room(inner_cells=16), EnvConfig())  # 4 x 4 m inside, walls 0.25 m
    yield world
    world.close()


def analytic_range(x, y, angle, lo, hi, max_range):
    """Distance from (x, y) along `angle` to the walls of the square [lo, hi]², capped."""
    dx, dy = math.cos(angle), math.sin(angle)
    candidates = []
    if dx > 1e-12: candidates.append((hi - x) / dx)
    if dx < -1e-12: candidates.append((lo - x) / dx)
    if dy > 1e-12: candidates.append((hi - y) / dy)
    if dy < -1e-12: candidates.append((lo - y) / dy)
    return min(min(candidates), max_range)


@pytest.mark.parametrize("x, y, heading", [(2.25, 2.25, 0.0), (1.0, 3.1, 0.7), (3.4, 0.9, -2.5)])
def test_lidar_matches_analytic_distances_in_a_square_room(room_world, x, y, heading):
    cfg = room_world.config
    ranges = room_world.scan((x, y, heading)) * cfg.max_range_m
    expected = [analytic_range(x, y, heading + a, 0.25, 4.25, cfg.max_range_m)
                for a in room_world.beam_angles]
    assert ranges.shape == (200,)
    assert np.max(np.abs(ranges - expected)) < 0.02  # metres


def test_lidar_never_sees_the_robot(room_world):
    room_world.reset_robot(2.25, 2.25, 0.0)
    ranges = room_world.scan() * room_world.config.max_range_m
    assert ranges.min() > 1.5  # the nearest wall is 2 m away; the robot's body is not seen


def test_forward_moves_by_wheel_speed_times_radius_times_time(room_world):
    cfg = room_world.config
    room_world.reset_robot(1.0, 2.25, 0.0)
    steps = 20
    for _ in range(steps):
        room_world.step(FORWARD)
    x, y, heading = room_world.pose()
    expected = cfg.wheel_speed_rad_s * room_world.robot.wheel_radius_m * steps * cfg.control_period_s
    assert x - 1.0 == pytest.approx(expected, rel=0.1)
    assert abs(y - 2.25) < 0.02 and abs(heading) < 0.02


@pytest.mark.parametrize("action, sign", [(LEFT, +1), (RIGHT, -1)])
def test_left_turns_counter_clockwise_and_right_clockwise(room_world, action, sign):
    cfg = room_world.config
    room_world.reset_robot(2.25, 2.25, 0.0)
    for _ in range(5):
        room_world.step(action)
    heading = room_world.pose()[2]
    # Pivoting on one wheel: yaw rate = v / wheel separation.
    rate = cfg.wheel_speed_rad_s * room_world.robot.wheel_radius_m / room_world.robot.wheel_separation_m
    assert sign * heading == pytest.approx(rate * 5 * cfg.control_period_s, rel=0.15)


def test_wheel_velocities_follow_section_3c():
    assert wheel_velocities(FORWARD, 4.0) == (4.0, 4.0)
    assert wheel_velocities(LEFT, 4.0) == (0.0, 4.0)
    assert wheel_velocities(RIGHT, 4.0) == (4.0, 0.0)
    with pytest.raises(ValueError, match="got 3"):
        wheel_velocities(3, 4.0)


def test_contact_with_a_wall_is_a_collision(room_world):
    room_world.reset_robot(2.25, 2.25, 0.0)
    assert not room_world.in_collision()
    for step in range(100):
        room_world.step(FORWARD)
        if room_world.in_collision():
            break
    x = room_world.pose()[0]
    assert room_world.in_collision()
    assert x == pytest.approx(4.25 - room_world.robot.body_length_m / 2, abs=0.06)


def test_real_map_world_builds():
    from explore_kit.world.maps import load_map

    world = World(load_map("real/tb3_sandbox"), EnvConfig())
    assert world.scan((0.0, 0.0, 0.0)).shape == (200,)
    world.close()
