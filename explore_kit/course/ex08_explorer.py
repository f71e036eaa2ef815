"""The checks of notebooks/08_what_it_takes_to_explore.ipynb's exercises (`check_ex_08_K`);
each compares the student's function with the library's, on cases it draws itself."""

from __future__ import annotations

import functools
import math

import numpy as np

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, wrong
from explore_kit.learn.explorer_train import step_reward
from explore_kit.world.map_view import crop_cell_of

REWARD_ANSWER = "(seen_after - seen_before) * cell_m2, minus collision_penalty_m2 where collided"
CROP_ANSWER = ("rotate (dx, dy) into the robot's frame: ahead = cos(h) dx + sin(h) dy, left = "
               "-sin(h) dx + cos(h) dy; then i = floor(ahead / scale + cells / 2), j likewise from left")


def _reward_cases(rng):
    for _ in range(20):
        n = int(rng.integers(1, 6))
        before = rng.integers(0, 500, size=n)
        after = before + rng.integers(0, 30, size=n)
        collided = rng.random(n) < 0.4
        yield before, after, collided, float(rng.choice([0.0625, 0.01, 0.25])), float(rng.choice([0.5, 2.0, 10.0]))


@exercise_check
def check_ex_08_2(my_reward):
    """my_reward(seen_before, seen_after, collided, cell_m2, penalty_m2) against `step_reward`."""
    if my_reward is None:
        return False, NOT_DONE
    rng = np.random.default_rng(8)
    for before, after, collided, cell, penalty in _reward_cases(rng):
        got = np.asarray(my_reward(before.copy(), after.copy(), collided.copy(), cell, penalty), dtype=float)
        want = step_reward(before, after, collided, cell, penalty)
        if got.shape != want.shape:
            return False, f"one reward per robot: {len(before)} robots gave shape {got.shape}"
        if np.allclose(got, want):
            continue
        if np.allclose(got, after * cell - np.where(collided, penalty, 0.0)) or np.allclose(got, after * cell):
            why = "that is the whole explored area so far; the reward is what this step added"
        elif np.allclose(got, (after - before) * cell):
            why = "a collision costs nothing in your reward"
        elif np.allclose(got, (after - before) * cell + np.where(collided, penalty, 0.0)):
            why = "a collision raises your reward"
        elif np.allclose(got, after - before - np.where(collided, penalty, 0.0)):
            why = "your reward counts cells, not square metres"
        else:
            why = "it differs from newly explored m² less the penalty on a collision"
        return wrong(f"for seen_before={before.tolist()}, seen_after={after.tolist()}, "
                     f"collided={collided.tolist()}: {why}",
                     hint="a robot that saw nothing new and did not collide earns exactly 0",
                     answer=REWARD_ANSWER)
    return True, "newly explored m², less the penalty on a collision, on 20 drawn cases"


@exercise_check
def check_ex_08_1(my_crop_cell):
    """my_crop_cell(point, pose, scale_m, cells) against `crop_cell_of`, headings all round."""
    if my_crop_cell is None:
        return False, NOT_DONE
    rng = np.random.default_rng(80)
    for k in range(200):
        pose = (float(rng.uniform(-5, 5)), float(rng.uniform(-5, 5)), float(rng.uniform(-math.pi, math.pi)))
        scale, cells = float(rng.choice([0.25, 1.0])), int(rng.choice([8, 16]))
        # the centre of a random crop cell (so no point lies on a border), or a point far off
        i, j = int(rng.integers(-2, cells + 2)), int(rng.integers(-2, cells + 2))
        ahead, left = (i - cells / 2 + 0.5) * scale, (j - cells / 2 + 0.5) * scale
        c, s = math.cos(pose[2]), math.sin(pose[2])
        point = (pose[0] + c * ahead - s * left, pose[1] + s * ahead + c * left)
        want = crop_cell_of(point, pose, scale, cells)
        got = my_crop_cell(point, pose, scale, cells)
        got = None if got is None else tuple(int(v) for v in got)
        if got == want:
            continue
        if want is not None and got == (want[1], want[0]):
            why = "i and j are swapped: i counts along the heading, j to the left"
        elif abs(pose[2]) > 0.1 and got == crop_cell_of(point, (pose[0], pose[1], 0.0), scale, cells):
            why = "your crop does not turn with the robot: it is aligned with the world's x axis"
        elif want is None:
            why = "the point lies outside the crop, so the answer is None"
        else:
            why = "the point lands in another crop cell"
        return wrong(f"point {tuple(round(v, 3) for v in point)} seen from pose "
                     f"{tuple(round(v, 3) for v in pose)} at {scale} m cells, {cells} x {cells}: {why}",
                     hint="the robot sits at the crop's centre: cell (cells/2, cells/2) starts right at it",
                     answer=CROP_ANSWER)
    return True, "the crop cell of 200 points, from poses facing every way"


# --- what the notebook's sections share, memoised so that each section can bind it again -------


@functools.lru_cache(maxsize=4)
def equal_scans(map_name: str = "map2", drive_steps: int = 60) -> dict:
    """Section 1's experiment: the first scan at the map's start on an empty map ("fresh", its
    view "fresh_view"), then `drive_steps` steps of 0.1 s of a reflex drive in the twin and the
    same scan at the same pose again ("again", the view "travelled"); "spec" is the ViewSpec.
    Memoised by arguments: treat the views as read-only."""
    if not isinstance(drive_steps, int) or drive_steps < 1:
        raise ValueError(f"drive_steps must be an int >= 1, not {drive_steps!r}.")
    from explore_kit import config
    from explore_kit.world.map_view import ExplorerView, ViewSpec
    from explore_kit.world.twin.world import TwinWorld

    world = TwinWorld(map_name, config.EnvConfig(), 1)
    world.reset([world.maps[0].start])
    scan, pose = world.ranges[0].copy(), tuple(world.states[0, :3])
    fresh_view, travelled = ExplorerView(), ExplorerView()
    fresh = fresh_view.observe(scan, pose)
    travelled.observe(scan, pose)
    for _ in range(drive_steps):        # forward while the front is clear, else left
        action = 0 if world.ranges[0][90:110].min() > 0.2 else 1
        world.step(np.array([action]))
        travelled.observe(world.ranges[0], world.states[0, :3], action)
    again = travelled.observe(scan, pose, 0)
    return dict(fresh=fresh, again=again, fresh_view=fresh_view, travelled=travelled, spec=ViewSpec())


def paper_arms_against(table: dict, map_name: str = "map2", baselines=("reflex", "frontier")) -> list[dict]:
    """The rows of a compare report (`results/compare.json`, read as a dict) where one of the
    paper's arms (extrinsic, curiosity) is compared with one of `baselines` on `map_name`."""
    if "comparisons" not in table:
        raise ValueError("a compare report is a dict with a 'comparisons' list.")
    return [r for r in table["comparisons"]
            if r["map"] == map_name and r["a"] in ("extrinsic", "curiosity") and r["b"] in baselines]
