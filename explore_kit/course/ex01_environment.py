"""The checks of notebooks/01_environment.ipynb's exercises (`check_ex_01_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import math
import re
from typing import Callable

import numpy as np

from explore_kit import config
from explore_kit.config import EnvConfig
from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_int, is_number, wrong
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


TURN_HINT = ("one wheel stands still, so the robot pivots about it: the moving wheel's rim speed "
             "is radius * wheel speed, and the heading turns by that speed over the wheel separation, "
             "each second of the control period; then convert radians to degrees")


@exercise_check
def check_ex_01_1(turn_deg_per_step: Callable, robot, env_cfg, measured_deg: float):
    """turn_deg_per_step(wheel speed, wheel radius, separation, period) against the simulator,
    at the kit's wheel speed and at half of it (so a constant cannot pass), then that it scales
    as physics says with the radius, the separation and the period (so the kit's own numbers
    written in cannot pass). The twin's motion is identified at the kit's wheel speed only, so
    where the default world is the twin (no pybullet) the half-speed turn is the measured one
    halved (pybullet turns 1.3 % more)."""
    r, sep, dt = robot.wheel_radius_m, robot.wheel_separation_m, env_cfg.control_period_s
    answer_text = (f"math.degrees(wheel_radius_m * wheel_speed_rad_s / wheel_separation_m * control_period_s) "
                   f"= {measured_deg:.2f} deg per step here")
    for speed, measured in ((env_cfg.wheel_speed_rad_s, measured_deg),
                            (env_cfg.wheel_speed_rad_s / 2, None)):
        if measured is None and EnvConfig().sim == "twin":
            measured = measured_deg * speed / env_cfg.wheel_speed_rad_s
        elif measured is None:
            measured = measured_turn_deg(speed)
        answer = turn_deg_per_step(speed, r, sep, dt)
        if not is_number(answer):
            return False, f"it returned {answer!r}, not a number of degrees"
        if abs(answer - measured) > 0.05 * abs(measured):
            side = "less" if answer > measured else "more"
            return wrong(f"at {speed} rad/s it says {answer:.2f} deg per step; the simulator turns "
                         f"{side} than that, by more than 5 % (radians instead of degrees? which wheel moves?)",
                         hint=TURN_HINT, answer=answer_text)
    base = turn_deg_per_step(env_cfg.wheel_speed_rad_s, r, sep, dt)
    for name, args, factor in (("wheel radius", (2 * r, sep, dt), 2.0), ("wheel separation", (r, 2 * sep, dt), 0.5),
                               ("control period", (r, sep, 2 * dt), 2.0)):
        scaled = turn_deg_per_step(env_cfg.wheel_speed_rad_s, *args)
        if not is_number(scaled) or not math.isclose(scaled, factor * base, rel_tol=0.02):
            shown = f"{scaled:.2f}" if is_number(scaled) else repr(scaled)
            return wrong(f"with twice the {name} it gives {shown} deg: a turn per step that the {name} "
                         f"does not change as physics says; use the arguments, not the kit's numbers",
                         hint=TURN_HINT, answer=answer_text)
    return True, f"{base:.2f} deg per step at {env_cfg.wheel_speed_rad_s} rad/s, as the simulator measures"


@exercise_check
def check_ex_01_2(answer, beam_angles_rad):
    """A beam within 1 degree of the heading."""
    if answer is None:
        return False, NOT_DONE
    if not is_int(answer) or not 0 <= answer < len(beam_angles_rad):
        return False, f"{answer!r} is not a beam index (an integer in 0..{len(beam_angles_rad) - 1})"
    angle = math.degrees(beam_angles_rad[answer])
    if abs(angle) >= 1.0:
        side = "left of" if angle > 0 else "right of"
        best = int(np.argmin(np.abs(np.asarray(beam_angles_rad))))
        return wrong(f"beam {answer} points more than 1 deg {side} the heading",
                     hint="`angles` holds every beam's angle from the heading [rad]: which one is nearest 0?",
                     answer=f"beam {best} ({math.degrees(beam_angles_rad[best]):+.2f} deg), np.argmin(np.abs(angles))")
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
    reflex_answer = ("drive forward while the beams ahead (about 80..119) see nothing closer than about "
                     "0.75 m (obs[80:120].min() >= 0.15), else turn left")
    if steps.mean() <= random_mean_steps:
        return wrong(f"{steps.mean():.0f} steps on average: no longer than random ({random_mean_steps:.0f})",
                     hint="look at the beams ahead of the robot (the middle of obs) and turn before they get short",
                     answer=reflex_answer)
    if area.mean() <= spin_area.mean() + margin_m2:
        return wrong(f"{area.mean():.1f} m² on average, spinning on the spot sees {spin_area.mean():.1f} m²: "
                     f"surviving is not exploring (needs {margin_m2:g} m² more than spin)",
                     hint="a policy that only turns never leaves its start: drive forward whenever the way is clear",
                     answer=reflex_answer)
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
def check_ex_01_4(hand_env, min_steps: int = 100, margin_m2: float = 10.0, demo_steps: int = 1):
    """Driving by hand: at least `min_steps` steps and `margin_m2` more than spinning sees. No
    more than the notebook's own `demo_steps` (its one demonstration press) is not attempted."""
    spin = spin_area_from_start("map1")
    steps, area = hand_env.steps, hand_env.coverage.area_m2
    if steps <= demo_steps:
        return False, NOT_DONE
    drive = ("on while the way ahead is clear, else turn to the roomier side (exercises.explorer does "
             f"this from code); at least {min_steps} steps and {margin_m2:g} m² more than spinning")
    if steps < min_steps:
        return wrong(f"{steps} steps driven so far; drive at least {min_steps}",
                     hint="a collision ends the episode: reset and drive again, turning before walls", answer=drive)
    if area <= spin + margin_m2:
        return wrong(f"{area:.1f} m² seen; spinning at the start sees {spin:.1f} m², drive to new places",
                     hint="leave the start's room: the LiDAR sees 5 m, so new places are farther than that",
                     answer=drive)
    return True, f"{steps} steps, {area:.1f} m² seen (spinning at the start: {spin:.1f} m²)"


# --- what the notebook's sections share, bound again by each section that needs it ------------

RANDOM_RE = re.compile(r"lasts ([\d.]+) steps on average \(median ([\d.]+), max (\d+)\) and explores ([\d.]+) m²")


def described_random_policy(occupancy_map) -> dict:
    """The random-policy numbers a map's description states (100 episodes from its start, seed
    0): mean_steps, median_steps, max_steps (steps of 0.1 s) and explored_m2 [m²]."""
    found = RANDOM_RE.search(getattr(occupancy_map, "description", "") or "")
    if not found:
        raise ValueError(f"the description of {getattr(occupancy_map, 'name', occupancy_map)!r} "
                         f"states no random-policy numbers.")
    keys = ("mean_steps", "median_steps", "max_steps", "explored_m2")
    return dict(zip(keys, map(float, found.groups())))


MEASURES = ("explored_m2", "steps", "collided")


def worlds_disagreeing(table: dict) -> list[tuple[str, str]]:
    """(map, policy) of the rows of a worlds-agree table (`results/worlds_agree.json`, read as a
    dict) where pybullet and the twin do not agree on at least one of the three measures."""
    if "rows" not in table:
        raise ValueError("a worlds-agree table is a dict with a 'rows' list.")
    return [(r["map"], r["policy"]) for r in table["rows"]
            if not all(r[m]["agree"] for m in MEASURES)]
