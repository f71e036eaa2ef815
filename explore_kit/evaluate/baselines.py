"""Policies that do not learn: the yardsticks every learned explorer is measured against.

Every policy here is a `explore_kit.world.episodes.Policy`, as is a loaded Q-network wrapped in
`explore_kit.learn.policies.QPolicy`:

    policy.reset(seed)              # a new episode (seed: the policy's own randomness, if any)
    action = policy.act(obs, pose)  # obs: 200 ranges in [0, 1]; pose: odometry (x, y, heading)

They see what the robot sees, the scan and its own pose, never the true map.

- `RandomPolicy`: uniformly random actions.
- `SpinPolicy`: always turn left. Under Eq. 8 alone it is optimal (it never collides), and it
  explores only what it sees from where it stands.
- `ReflexPolicy`: drive forward while the front beams are clear, else turn to the roomier side.
- `WallFollowerPolicy`: keep a wall on the right (or left) at a set distance.
- `FrontierPolicy`: frontier exploration after Yamauchi (1997): its own occupancy grid, the
  nearest frontier, a path to it, and a safety veto from the scan and its map
  (see `explore_kit.evaluate.frontier`).

`make_baseline(name)` builds one by its name, a key of `BASELINES`.
"""

from __future__ import annotations

import inspect
import math

import numpy as np

from explore_kit.config import EnvConfig, check_choice
from explore_kit.evaluate.frontier import frontier_cells, plan_to_frontier, plan_to_point, plan_to_room
from explore_kit.world.episodes import Policy
from explore_kit.world.mapping import UNKNOWN, ExplorationGrid, Footprint, predict_poses
from explore_kit.world.sim import FORWARD, LEFT, RIGHT, beam_angles_rad, beam_endpoints


class RandomPolicy(Policy):
    """Uniformly random actions, from a generator seeded at every reset."""

    name = "random"

    def __init__(self):
        self.rng = np.random.default_rng(0)

    def reset(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def act(self, obs, pose) -> int:
        return int(self.rng.integers(3))


class SpinPolicy(Policy):
    """Always turn left: survives every episode, and sees only what one spot shows."""

    name = "spin"

    def act(self, obs, pose) -> int:
        return LEFT


class ReflexPolicy(Policy):
    """An obstacle avoider in three lines: forward while the front `front_beams` beams are
    clear beyond `clear_m` [m], else turn towards the side whose beams read longer on average.
    """

    name = "reflex"

    def __init__(self, config: EnvConfig | None = None, front_beams: int = 50, clear_m: float = 0.7):
        self.config = config if config is not None else EnvConfig()
        n = self.config.n_beams
        self.front = slice((n - front_beams) // 2, (n + front_beams) // 2)
        self.clear = clear_m / self.config.max_range_m  # in the units of obs
        self.half = n // 2

    def act(self, obs, pose) -> int:
        if obs[self.front].min() > self.clear:
            return FORWARD
        # Beams run from the right (index 0) to the left (index n-1).
        return LEFT if obs[self.half:].mean() > obs[:self.half].mean() else RIGHT


def scan_points(obs: np.ndarray, config: EnvConfig, within_m: float = 5.0) -> np.ndarray:
    """The scan's hits (n, 2) [m] in the robot's frame (x ahead, y left), those nearer than
    `within_m` [m]; beams that hit nothing are left out."""
    dist = np.asarray(obs, dtype=np.float64) * config.max_range_m
    keep = (obs < 1.0) & (dist < within_m)
    return np.stack(beam_endpoints((0.0, 0.0, 0.0), beam_angles_rad(config)[keep], dist[keep]),
                    axis=1)


class WallFollowerPolicy(Policy):
    """A right-hand wall follower (left-hand with `side="left"`), from the scan alone.

    Turn away from the wall when something is ahead within `front_m` [m] or the wall is
    nearer than `near_m` [m]; turn towards it when it is farther than `far_m` [m] but
    nearer than `lost_m` [m]; else drive forward (along the wall, or on to find one).
    Distances come from the scan's hits in the robot's frame: ahead is the strip a little
    wider than the body, the wall is the nearest hit beside it, on the chosen side.
    """

    name = "wall"

    def __init__(self, config: EnvConfig | None = None, side: str = "right",
                 near_m: float = 0.45, far_m: float = 0.75, lost_m: float = 1.0,
                 front_m: float = 0.75):
        if side not in ("right", "left"):
            raise ValueError(f"side must be 'right' or 'left', got {side!r}.")
        self.config = config if config is not None else EnvConfig()
        self.sign = -1.0 if side == "right" else 1.0  # the wall's side, as the sign of y
        self.toward, self.away = (RIGHT, LEFT) if side == "right" else (LEFT, RIGHT)
        self.near, self.far, self.lost, self.front = near_m, far_m, lost_m, front_m
        self.half_width = Footprint.from_urdf(self.config.robot_urdf).half_width_m + 0.1

    def act(self, obs, pose) -> int:
        pts = scan_points(obs, self.config)
        ahead = pts[np.abs(pts[:, 1]) < self.half_width, 0]
        beside = pts[(pts[:, 1] * self.sign > 0) & (pts[:, 0] < self.far), 1] * self.sign
        wall = beside.min() if beside.size else math.inf
        if (ahead.size and ahead.min() < self.front) or wall < self.near:
            return self.away
        if self.far < wall < self.lost:
            return self.toward
        return FORWARD


def wrap_angle(a: float) -> float:
    """An angle [rad] wrapped into [-pi, pi)."""
    return (a + math.pi) % (2 * math.pi) - math.pi


class FrontierPolicy(Policy):
    """Frontier exploration (Yamauchi 1997) with the robot's three actions.

    Every step it
    1. adds the scan to its own grid (`ExplorationGrid`), from the scan and pose only;
    2. picks a new goal when the goal has been seen, reached, or not come nearer for
       `patience` steps: the nearest frontier by path cost on the known grid, kept clear of
       walls by the body (`plan_to_frontier`); every `replan_every` steps it replans the
       path to the same goal on the grown map (`plan_to_point`); when no frontier can be
       reached so, it plans through doors the body only fits through straight (`squeeze`);
    3. steers towards the path point `lookahead_m` [m] ahead: turns until the heading is
       within `aligned_deg` of it, drives while it stays within `off_course_deg`; at the
       goal it turns to face the unknown beyond it;
    4. vetoes any action after which the body could not go on clear of the walls, by the
       current scan and the grid's walls, for `horizon` steps (`_safe`).
    With no frontier left to reach it goes to the nearest spot with room to turn
    (`plan_to_room`) and turns there, looking around.
    """

    name = "frontier"

    def __init__(self, config: EnvConfig | None = None, resolution_m: float = 0.1,
                 replan_every: int = 10, lookahead_m: float = 0.5, aligned_deg: float = 10.0,
                 off_course_deg: float = 25.0, reached_m: float = 0.25, margin_m: float = 0.03,
                 patience: int = 40, horizon: int = 14):
        self.config = config if config is not None else EnvConfig()
        self.footprint = Footprint.from_urdf(self.config.robot_urdf)
        self.grid = ExplorationGrid(self.config, resolution_m)
        self.replan_every, self.lookahead = replan_every, lookahead_m
        self.aligned, self.off_course = math.radians(aligned_deg), math.radians(off_course_deg)
        self.reached, self.margin, self.patience = reached_m, margin_m, patience
        self.horizon = horizon
        self.reset(0)

    def reset(self, seed: int) -> None:
        self.grid.reset()
        self.plan = None          # the current Plan, or None
        self.goal = None          # its goal (x, y) [m]
        self.look = None          # a frontier goal: a point beyond it, into the unknown (x, y) [m]
        self.since_plan = 0       # steps since the last plan
        self.banned = []          # frontier goals (x, y) [m] given up on
        self.turning = None       # LEFT or RIGHT while a turn is under way
        self.toward = LEFT        # the turn towards the aim point
        self.last_action = FORWARD
        self.vetoed = False       # did the safety veto the wanted action last step?
        self.best_gap, self.stalled = math.inf, 0

    # --- one step ------------------------------------------------------------------------

    def act(self, obs, pose) -> int:
        self.grid.update(pose, obs)
        centre = self.footprint.axle_centre(pose)
        self.since_plan += 1
        if self._replan_due(centre, pose):
            self._replan(centre)
        wanted = self._steer(pose, centre)
        action = self._safe(wanted, obs, pose)
        self.turning = action if action != FORWARD else None
        self.last_action = action
        return action

    def _replan_due(self, centre, pose) -> bool:
        if self.plan is None or self.since_plan >= self.replan_every:
            return True
        if self.look is None:
            return False  # on the way to room to turn, or turning there
        if not self._still_frontier():
            return True  # the goal has been seen
        gap = math.dist(centre, self.goal)
        if gap < self.best_gap - 0.1:
            self.best_gap, self.stalled = gap, 0
        else:
            self.stalled += 1
        facing = abs(self._bearing(pose, centre, self.look)) < self.off_course
        if (gap < self.reached and facing) or self.stalled > self.patience:
            self.banned.append(self.goal)  # reached, or no nearer for long: not to be seen
            return True
        return False

    def _given_up(self) -> bool:
        """Was the current goal just given up on (banned)?"""
        return bool(self.banned) and self.banned[-1] == self.goal

    def _still_frontier(self) -> bool:
        row, col = self.grid.cell_of(*self.goal)
        window = self.grid.state[max(row - 1, 0):row + 2, max(col - 1, 0):col + 2]
        return bool(frontier_cells(window).any())

    def _replan(self, centre) -> None:
        self.since_plan, self.turning = 0, None
        old_goal = self.goal
        # Paths with room for the whole body first; only if nothing can be reached so, paths
        # through doors the body fits through straight (a 0.6 m door shuts the first kind).
        plan = self._plan_exploring(centre, squeeze=False) or self._plan_exploring(centre, squeeze=True)
        exploring = plan is not None
        if not exploring:  # nothing left to explore that can be reached
            plan = plan_to_room(self.grid, centre, self.footprint)
        self.plan = plan
        self.goal = None if plan is None else tuple(plan.path_m[-1])
        self.look = self._into_unknown(self.goal) if exploring else None
        if self.goal is not None and (old_goal is None or math.dist(old_goal, self.goal) > 0.5):
            self.best_gap, self.stalled = math.inf, 0  # a new goal: a new watch on progress

    def _plan_exploring(self, centre, squeeze: bool):
        """A fresh path to the goal if it is still worth seeing, else to the nearest
        frontier not given up on; None if neither can be reached."""
        plan = None
        if self.look is not None and self._still_frontier() and not self._given_up():
            plan = plan_to_point(self.grid, centre, self.goal, self.footprint, squeeze=squeeze)
        if plan is None:
            plan = plan_to_frontier(self.grid, centre, self.footprint, banned=self.banned, squeeze=squeeze)
        return plan

    def _into_unknown(self, goal) -> tuple[float, float]:
        """A point 1 m from the goal towards the unknown cells around it."""
        row, col = (int(v) for v in self.grid.cell_of(*goal))
        k = round(1.0 / self.grid.resolution_m)
        r0, c0 = max(row - k, 0), max(col - k, 0)
        rows, cols = np.nonzero(self.grid.state[r0:row + k + 1, c0:col + k + 1] == UNKNOWN)
        if len(rows) == 0:
            return goal
        dx, dy = (cols + c0 - col).mean(), (rows + r0 - row).mean()
        norm = math.hypot(dx, dy) or 1.0
        return goal[0] + dx / norm, goal[1] + dy / norm

    # --- steering ------------------------------------------------------------------------

    @staticmethod
    def _bearing(pose, centre, point) -> float:
        """Angle [rad] from the heading to `point`, as seen from the axle centre."""
        return wrap_angle(math.atan2(point[1] - centre[1], point[0] - centre[0]) - pose[2])

    def _aim(self, centre) -> tuple[float, float] | None:
        """The point to steer to: the first path point `lookahead_m` [m] from the robot,
        past the path point nearest it. Nearer the goal than that: the point into the
        unknown beyond a frontier goal, or None on reaching a spot with room to turn."""
        path = self.plan.path_m
        nearest = int(np.argmin(np.hypot(*(path - centre).T)))
        ahead = np.flatnonzero(np.hypot(*(path[nearest:] - centre).T) >= self.lookahead)
        if len(ahead):
            return tuple(path[nearest + ahead[0]])
        if self.look is not None:
            return self.look
        return None if math.dist(centre, self.goal) < self.reached else self.goal

    def _steer(self, pose, centre) -> int:
        aim = None if self.plan is None else self._aim(centre)
        if aim is None:
            return self.turning or LEFT  # nowhere to go: look around
        error = self._bearing(pose, centre, aim)
        self.toward = LEFT if error > 0 else RIGHT
        if self.turning is not None and abs(error) > self.aligned:
            return self.turning  # finish the turn under way (the lag adds about a step)
        return self.toward if abs(error) > self.off_course else FORWARD

    # --- safety --------------------------------------------------------------------------

    def veto(self, wanted: int, obs, pose, toward: int) -> int:
        """The safety veto alone, for another policy's action (`evaluate.vetoed`): adds the
        scan to the grid, then `wanted` if it is safe, else the safest action (`_safe`);
        `toward` (LEFT or RIGHT) is the turn to try first when a drive is vetoed."""
        self.grid.update(pose, obs)
        self.toward = toward
        action = self._safe(wanted, obs, pose)
        self.turning = action if action != FORWARD else None
        self.last_action = action
        return action

    def _safe(self, wanted: int, obs, pose) -> int:
        """`wanted` if the robot can go on clear of every wall point after it for the next
        steps (see `_clear_run`), else the action that can go on clear the longest."""
        x, y, heading = pose
        body = scan_points(obs, self.config, within_m=1.2)
        c, s = math.cos(heading), math.sin(heading)
        scan = np.stack([x + c * body[:, 0] - s * body[:, 1], y + s * body[:, 0] + c * body[:, 1]], 1)
        walls = self.grid.occupied_points(x, y, 1.2)
        turn = self.toward if wanted == FORWARD else wanted
        if self.vetoed and self.last_action != FORWARD:
            # Both pivots move the body forward, so turning back and forth creeps into the
            # wall: once the veto has turned one way, keep turning that way while it can.
            turn = self.last_action
        other = RIGHT if turn == LEFT else LEFT
        order = (FORWARD, turn, other) if wanted == FORWARD else (turn, other, FORWARD)
        runs = []
        for action in order:
            runs.append(self._clear_run(pose, action, scan, walls))
            if runs[-1] == self.horizon:
                break
        action = order[int(np.argmax(runs))]  # the first of the longest runs
        self.vetoed = action != wanted
        return action

    def _clear_run(self, pose, action, scan, walls) -> int:
        """How many steps, up to `horizon`, the body stays clear of the wall points if the
        robot takes `action` for two steps and then goes on in the best way: after a drive,
        drive on or turn either way; after a turn, turn on or drive (turning back would
        only creep forward).

        The robot is still carrying out its last action for about a step (the lag), so that
        step comes first. Asking for a way on, not just two clear steps, keeps a turn or a
        drive from ending where nothing more is possible: there is no reverse.
        """
        first = predict_poses(pose, [self.last_action, action, action], self.footprint, self.config)
        hit = self._hits(first, scan, walls)
        if hit.any():
            return int(np.argmax(hit))
        best = 0
        for then in ((FORWARD, LEFT, RIGHT) if action == FORWARD else (action, FORWARD)):
            onward = [action] + [then] * (self.horizon - len(first) - 1)
            hit = self._hits(predict_poses(first[-1], onward, self.footprint, self.config), scan, walls)
            best = max(best, int(np.argmax(hit)) if hit.any() else len(onward))
            if best == len(onward):
                break
        return len(first) + best

    def _hits(self, poses, scan, walls) -> np.ndarray:
        cell = self.grid.resolution_m / 2  # a wall cell's centre may be half a cell off
        return (self.footprint.hits(poses, scan, self.margin)
                | self.footprint.hits(poses, walls, self.margin + cell))


BASELINES = {
    "random": RandomPolicy,
    "spin": SpinPolicy,
    "reflex": ReflexPolicy,
    "wall": WallFollowerPolicy,
    "frontier": FrontierPolicy,
}
"""The baselines by name; `make_baseline` builds one."""


def make_baseline(name: str, config: EnvConfig | None = None) -> Policy:
    """A new baseline policy by its name (a key of `BASELINES`), for the env's `config`."""
    check_choice(name, tuple(BASELINES), "baseline")
    cls = BASELINES[name]
    return cls(config) if "config" in inspect.signature(cls).parameters else cls()
