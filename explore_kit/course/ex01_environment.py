"""The checks of notebooks/01_environment.ipynb's exercises (`check_ex_01_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from explore_kit import config
from explore_kit.config import EnvConfig
from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_int, is_number
from explore_kit.learn import train
from explore_kit.world.env import ExploreEnv


def measured_turn_deg(wheel_speed_rad_s: float, steps: int = 12) -> float:
    """Mean heading change [deg] per 'left' step the simulator gives at this wheel speed
    (after 3 steps of acceleration), in Map-1's open lower hall."""
    env = ExploreEnv("map1", EnvConfig(wheel_speed_rad_s=wheel_speed_rad_s))
    env.reset(options={"pose": (3.875, 1.875, 0.0)})
    headings = [env.pose[2]]
    for _ in range(steps):
        _, _, terminated, _, info = env.step(1)
        headings.append(info["pose"][2])
        if terminated:
            break
    env.close()
    return float(np.degrees(np.diff(np.unwrap(headings))[3:]).mean())


@exercise_check
def check_ex_01_1(turn_deg_per_step: Callable, robot, env_cfg, measured_deg: float):
    """turn_deg_per_step(wheel speed, wheel radius, separation, period) against the simulator,
    at the kit's wheel speed and at half of it (so a constant cannot pass). The twin's motion
    is identified at the kit's wheel speed only, so where the default world is the twin (no
    pybullet) the half-speed turn is the measured one halved (pybullet turns 1.3 % more)."""
    for speed, measured in ((env_cfg.wheel_speed_rad_s, measured_deg),
                            (env_cfg.wheel_speed_rad_s / 2, None)):
        if measured is None and EnvConfig().sim == "twin":
            measured = measured_deg * speed / env_cfg.wheel_speed_rad_s
        elif measured is None:
            measured = measured_turn_deg(speed)
        answer = turn_deg_per_step(speed, robot.wheel_radius_m, robot.wheel_separation_m,
                                   env_cfg.control_period_s)
        if not is_number(answer):
            return False, f"it returned {answer!r}, not a number of degrees"
        if abs(answer - measured) > 0.05 * abs(measured):
            return False, (f"at {speed} rad/s it says {answer:.2f} deg per step; the simulator "
                           f"turns {measured:.2f}")
    return True, f"{answer:.2f} deg per step at {speed} rad/s, as the simulator measures"


@exercise_check
def check_ex_01_2(answer, beam_angles_rad):
    """A beam within 1 degree of the heading."""
    if answer is None:
        return False, NOT_DONE
    if not is_int(answer) or not 0 <= answer < len(beam_angles_rad):
        return False, f"{answer!r} is not a beam index in 0..{len(beam_angles_rad) - 1}"
    angle = math.degrees(beam_angles_rad[answer])
    if abs(angle) >= 1.0:
        return False, f"beam {answer} points {angle:+.1f} deg from the heading"
    return True, f"beam {answer} points {angle:+.2f} deg from the heading"


def _episodes(policy, seeds=(0, 1, 2)):
    """Steps and explored m² of `policy(obs)` on Map-1 from the random start poses of these
    seeds (the paper's 400-step limit)."""
    env = train.make_env("map1", config.paper())
    rows = [train.run_episode(env, policy, seed=s) for s in seeds]
    env.close()
    return np.array([r["steps"] for r in rows]), np.array([r["coverage_m2"] for r in rows])


@exercise_check
def check_ex_01_3(reflex_policy: Callable, random_mean_steps: float, margin_m2: float = 2.0):
    """A reflex policy that lasts longer than random driving AND sees more than spinning on the
    spot (always 'left') from the same 3 random starts of Map-1."""
    action = reflex_policy(np.ones(200, dtype=np.float32))
    if not is_int(action) or action not in (0, 1, 2):
        return False, f"it returned {action!r} for an empty scan; an action is 0, 1 or 2"
    steps, area = _episodes(lambda obs: int(reflex_policy(obs)))
    _, spin_area = _episodes(lambda obs: 1)
    if steps.mean() <= random_mean_steps:
        return False, f"{steps.mean():.0f} steps on average: no longer than random ({random_mean_steps:.0f})"
    if area.mean() <= spin_area.mean() + margin_m2:
        return False, (f"{area.mean():.1f} m² on average, spinning on the spot sees {spin_area.mean():.1f} m²: "
                       f"surviving is not exploring (needs {margin_m2:g} m² more than spin)")
    return True, (f"{steps.mean():.0f} steps (random {random_mean_steps:.0f}) and {area.mean():.1f} m² "
                  f"(spin {spin_area.mean():.1f} m²) on average over 3 starts")


def spin_area_from_start(map_name: str = "map1", seed: int = 0) -> float:
    """Explored m² of always-'left' for 400 steps from the map's own start pose."""
    env = ExploreEnv(map_name)
    env.reset(seed=seed)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(1)
        done = terminated or truncated
    area = env.coverage.area_m2
    env.close()
    return float(area)


@exercise_check
def check_ex_01_4(hand_env, min_steps: int = 100, margin_m2: float = 10.0):
    """Driving by hand: at least `min_steps` steps and `margin_m2` more than spinning sees."""
    spin = spin_area_from_start("map1")
    steps, area = hand_env.steps, hand_env.coverage.area_m2
    if steps < min_steps:
        return False, f"{steps} steps driven so far; drive at least {min_steps}"
    if area <= spin + margin_m2:
        return False, f"{area:.1f} m² seen; spinning at the start sees {spin:.1f} m², drive to new places"
    return True, f"{steps} steps, {area:.1f} m² seen (spinning at the start: {spin:.1f} m²)"
