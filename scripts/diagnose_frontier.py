"""Why does the frontier explorer fall below the reflex on unseen office layouts?

A diagnosis script (changes no library file). It

1. draws office-like test layouts in the kit's ASCII YAML format under /tmp/frontier_maps/
   (narrow doors of 0.5 / 0.75 / 1.0 m, a long corridor with many side rooms, an open hall
   with pillars, dead ends);
2. runs frontier / reflex / wall from fixed starts (`make_start_set`) on the twin (or
   pybullet with --sim pybullet) and records explored m2 and collisions;
3. runs an instrumented copy of `FrontierPolicy` that records why it stops exploring:
   when `plan_to_frontier` finds nothing (and what frontiers were left: too little room,
   in a small cluster, or cut off by the planner's wall clearance), goals given up for lack
   of progress, `_safe` vetoes, steps turning in place, goal oscillation;
4. runs candidate fixes (subclasses, no library change) on all layouts and on Map-2.

    .venv/bin/python scripts/diagnose_frontier.py --maps all --variants base,block,... --n 20
    .venv/bin/python scripts/diagnose_frontier.py --maps map2 --n 50 --variants base,fix

Findings (twin, 2026-12-18; n starts per layout from make_start_set(seed 0); Map-2: its 50
fixed starts): the kit's explorer stops exploring early on corridors of 1.0-1.25 m because
`plan_to_frontier` counts a goal's cluster (min_cluster=6) only over frontier cells with
goal_room_m=0.45 m of room: across such a corridor only 1-3 cells have that room, so every
frontier there is "too small" (stop reason "roomy_part_of_cluster_small" in 39 of 50 base
episodes on the layouts). Variant "whole" (cluster counted on all frontier cells) lifted
narrow_office 8.0 -> 23.2 m2, long_corridor 19.0 -> 30.9, dead_ends 62.9 -> 69.6, office_doors
50.5 -> 53.4, and Map-2 36.8 -> 37.9 (but 2 collisions against 0); it is now the kit's
(frontier.plan_to_frontier), so "base" below is the fixed explorer and the variants are
further candidates on top of it. results/frontier_generated.md measures the fix on generated
held-out maps. A second fix (9e7d9a3) plans through doors the body fits through only straight
when nothing else can be reached (`squeeze`; `Instrumented._replan` follows it);
results/frontier_layouts.md holds this script's table with both fixes.

Prints a table (mean explored m2 [min, max], collisions, and the stop reasons) per layout,
policy and variant; --json writes the rows.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections import Counter
from dataclasses import dataclass
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.evaluate import frontier as F
from explore_kit.evaluate.baselines import FrontierPolicy, make_baseline, scan_points
from explore_kit.world.env import ExploreEnv
from explore_kit.world.episodes import run_test_episode
from explore_kit.world.mapping import FREE, Footprint
from explore_kit.world.maps import load_map
from explore_kit.world.sim import FORWARD, LEFT, RIGHT
from explore_kit.world.starts import load_start_set, make_start_set

MAP_DIR = Path("/tmp/frontier_maps")
RES = 0.25  # m per character


# --- layouts ------------------------------------------------------------------------------------


def blank(w: int, h: int) -> list[list[str]]:
    """A w x h grid (chars) with a 2-char wall border and free inside."""
    g = [["#"] * w for _ in range(h)]
    for r in range(2, h - 2):
        for c in range(2, w - 2):
            g[r][c] = "."
    return g


def fill(g, r0, r1, c0, c1, ch="#"):
    for r in range(r0, r1):
        for c in range(c0, c1):
            g[r][c] = ch


def office_doors():
    """16 x 10 m: a 1.5 m corridor across the middle, 4 rooms above and 4 below (3.5 x 3.5 m),
    doors of 0.5, 0.75, 1.0 and 1.25 m (2, 3, 4, 5 chars)."""
    w, h = 64, 40
    g = blank(w, h)
    # corridor rows 17..22 (6 chars = 1.5 m); walls rows 15..16 and 23..24
    fill(g, 15, 17, 2, w - 2)
    fill(g, 23, 25, 2, w - 2)
    # room partitions (2 chars thick) every 15 chars
    for c in (16, 31, 46):
        fill(g, 2, 15, c, c + 2)
        fill(g, 25, h - 2, c, c + 2)
    doors = [2, 3, 4, 5]
    for i, c0 in enumerate((2, 18, 33, 48)):
        d = doors[i % 4]
        fill(g, 15, 17, c0 + 5, c0 + 5 + d, ".")
        d = doors[(i + 2) % 4]
        fill(g, 23, 25, c0 + 5, c0 + 5 + d, ".")
    return g


def long_corridor():
    """24 x 7 m: a 1.25 m corridor with 9 side rooms on each side (2.25 m wide, 2.5 m deep),
    doors alternating 0.75 and 1.0 m."""
    w, h = 96, 28
    g = blank(w, h)
    fill(g, 11, 13, 2, w - 2)      # corridor walls: corridor rows 13..17 (5 chars)
    fill(g, 18, 20, 2, w - 2)
    for k, c in enumerate(range(11, w - 2, 10)):
        fill(g, 2, 11, c, c + 1)
        fill(g, 20, h - 2, c, c + 1)
    for k, c0 in enumerate(range(2, w - 4, 10)):
        d = 3 if k % 2 == 0 else 4
        fill(g, 11, 13, c0 + 3, c0 + 3 + d, ".")
        d = 4 if k % 2 == 0 else 3
        fill(g, 18, 20, c0 + 3, c0 + 3 + d, ".")
    return g


def hall_pillars():
    """14 x 10 m open hall with 0.5 m pillars on a 2 m grid, a side room behind a 1.0 m door."""
    w, h = 56, 40
    g = blank(w, h)
    for r in range(8, 30, 8):
        for c in range(8, 40, 8):
            fill(g, r, r + 2, c, c + 2)
    fill(g, 2, h - 2, 42, 44)      # a wall with a 1.0 m door into a 3 m wide room
    fill(g, 18, 22, 42, 44, ".")
    fill(g, 20, 22, 44, 54)        # and a 0.75 m gap in the room's own partition
    fill(g, 20, 22, 47, 50, ".")
    return g


def dead_ends():
    """14 x 10 m: a hall at the bottom with a comb of dead-end corridors above it,
    1.0, 0.75, 1.25, 0.75, 1.0 m wide and 5 m long; an L-shaped dead end at the right."""
    w, h = 56, 40
    g = blank(w, h)
    fill(g, 2, 24, 2, w - 2)       # solid block, corridors carved into it
    c = 4
    for width in (4, 3, 5, 3, 4):
        fill(g, 4, 24, c, c + width, ".")
        c += width + 4
    fill(g, 4, 24, 46, 50, ".")    # L: up, then left
    fill(g, 4, 8, 38, 50, ".")
    return g


def narrow_office():
    """14 x 10 m: a 1.0 m corridor ring round a block of rooms, 0.75 m doors (cellular office)."""
    w, h = 56, 40
    g = blank(w, h)
    fill(g, 6, 34, 6, 50)          # block of rooms inside a 1.0 m ring corridor (rows/cols 2..5)
    fill(g, 8, 32, 8, 48, ".")     # hollow it: rooms inside
    fill(g, 19, 21, 8, 48)         # a wall across the middle
    for c in (18, 28, 38):         # partitions: 8 rooms
        fill(g, 8, 32, c, c + 2)
    for c0 in (8, 20, 30, 40):     # 0.75 m doors from the ring into every room
        fill(g, 6, 8, c0 + 3, c0 + 6, ".")
        fill(g, 32, 34, c0 + 3, c0 + 6, ".")
    return g


LAYOUTS = {"office_doors": office_doors, "long_corridor": long_corridor,
           "hall_pillars": hall_pillars, "dead_ends": dead_ends, "narrow_office": narrow_office}


def write_layouts() -> dict[str, Path]:
    MAP_DIR.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, make in LAYOUTS.items():
        g = make()
        text = "\n".join("  " + "".join(row) for row in g)
        # a start: the first cell with room (any; episodes use make_start_set)
        path = MAP_DIR / f"{name}.yaml"
        path.write_text(f"name: {name}\ndescription: >-\n  {make.__doc__.split(chr(10))[0]}\n"
                        f"resolution: {RES}\ngrid: |\n{text}\n")
        out[name] = path
    return out


def map_and_starts(name: str, n: int):
    if name == "map2":
        return "map2", load_start_set("map2")[:n]
    path = MAP_DIR / f"{name}.yaml"
    occ = load_map(path)
    return str(path), make_start_set(occ, n, seed=0, clearance_m=EnvConfig().start_clearance_m)


# --- instrumented frontier policy, and candidate fixes -------------------------------------------


@dataclass(frozen=True)
class _FP(Footprint):
    """A Footprint whose planning radius (block_m = body_radius_m + margin) can be set."""

    plan_radius_m: float = 0.29

    @property
    def body_radius_m(self) -> float:  # used by path_costs only
        return self.plan_radius_m


class Instrumented(FrontierPolicy):
    """FrontierPolicy, with counters; the knobs are candidate fixes (defaults: the kit's)."""

    def __init__(self, config=None, plan_radius_m=None, goal_room_m=0.45, min_cluster=6,
                 reachable_goal=False, unban=False, patience=40, safe="kit", penalty=3.0, **kw):
        super().__init__(config, patience=patience, **kw)
        fp = self.footprint
        self.plan_fp = fp if plan_radius_m is None else _FP(
            fp.front_m, fp.back_m, fp.half_width_m, fp.axle_x_m, fp.half_track_m,
            fp.wheel_radius_m, plan_radius_m)
        self.goal_room_m, self.min_cluster = goal_room_m, min_cluster
        self.reachable_goal, self.unban, self.safe_mode = reachable_goal, unban, safe
        self.penalty = penalty

    def reset(self, seed):
        super().reset(seed)
        self.stats = Counter()
        self.goals = []
        self.stop_step = None
        self.stop_why = None
        self.step_no = 0

    def act(self, obs, pose):
        self.step_no += 1
        action = super().act(obs, pose)
        if action != FORWARD:
            self.stats["turn_steps"] += 1
        if self.look is None:
            self.stats["not_exploring_steps"] += 1
        return action

    def _replan_due(self, centre, pose):
        n_banned = len(self.banned)
        due = super()._replan_due(centre, pose)
        if len(self.banned) > n_banned:
            self.stats["ban_stalled" if self.stalled > self.patience else "ban_reached"] += 1
        return due

    def _plan_frontier(self, centre, squeeze=False):
        return F.plan_to_frontier(self.grid, centre, self.plan_fp, penalty=self.penalty,
                                  min_cluster=self.min_cluster, goal_room_m=self.goal_room_m,
                                  banned=self.banned, squeeze=squeeze)

    def _plan_exploring(self, centre, squeeze):
        """FrontierPolicy._plan_exploring with this policy's knobs and counters."""
        plan = None
        if self.look is not None and self._still_frontier() and not self._given_up():
            plan = F.plan_to_point(self.grid, centre, self.goal, self.plan_fp, penalty=self.penalty,
                                   squeeze=squeeze)
            if plan is None:
                self.stats["point_plan_failed"] += 1
        return plan or self._plan_frontier(centre, squeeze)

    def _replan(self, centre):
        self.since_plan, self.turning = 0, None
        old_goal = self.goal
        self.stats["replans"] += 1
        # As the kit's explorer: paths with room for the whole body first, then squeezing.
        plan = self._plan_exploring(centre, squeeze=False)
        if plan is None:
            plan = self._plan_exploring(centre, squeeze=True)
            self.stats["squeezed_plans"] += plan is not None
        if plan is None and self.unban and self.banned:
            # candidate: forget given-up goals once nothing else is left
            self.stats["unbans"] += 1
            self.banned = []
            plan = self._plan_frontier(centre) or self._plan_frontier(centre, squeeze=True)
        exploring = plan is not None
        if not exploring:
            self.stats["frontier_plan_failed"] += 1
            if self.stop_step is None:
                self.stop_step = self.step_no
                self.stop_why = self._why_no_frontier(centre)
            plan = F.plan_to_room(self.grid, centre, self.plan_fp, penalty=self.penalty)
            if plan is None:
                self.stats["room_plan_failed"] += 1
        else:
            if self.stop_step is not None:
                self.stats["resumed"] += 1
        self.plan = plan
        self.goal = None if plan is None else tuple(plan.path_m[-1])
        self.look = self._into_unknown(self.goal) if exploring else None
        if self.goal is not None and (old_goal is None or math.dist(old_goal, self.goal) > 0.5):
            self.best_gap, self.stalled = math.inf, 0
            if exploring:
                self.stats["goal_switches"] += 1
                if any(math.dist(g, self.goal) < 0.5 for g in self.goals[-4:-1]):
                    self.stats["oscillations"] += 1  # back to a goal held 2-3 goals ago
                self.goals.append(self.goal)

    def _why_no_frontier(self, centre) -> str:
        """Why plan_to_frontier found nothing: which filter removed the frontiers left."""
        g = self.grid
        front = F.frontier_cells(g.state)
        if not front.any():
            return "none_left"
        start = tuple(int(v) for v in g.cell_of(*centre))
        cost, room = F.path_costs(g, start, self.plan_fp, 0.04, self.penalty, squeeze=True)
        # cells reachable by the planner
        free_cost = np.where(np.isfinite(cost), cost, np.inf)
        reach = self._reachable(free_cost, start)
        roomy = front & (room >= self.goal_room_m)
        reach_any = self._reachable(np.where(g.state == FREE, 1.0, np.inf), start)
        n_front = int(front.sum())
        if (roomy & reach).any():
            cand = roomy & reach
            rows, cols = np.nonzero(cand)
            ban_r = 0.5 / g.resolution_m
            banned_cells = [g.cell_of(x, y) for x, y in self.banned]
            unbanned = [(r, c) for r, c in zip(rows, cols)
                        if not any(math.hypot(r - br, c - bc) < ban_r for br, bc in banned_cells)]
            if not unbanned:
                return "all_banned"
            big_all = max(F.cluster_size(front, r, c, 50)[0] for r, c in unbanned[:50])
            big = max(F.cluster_size(roomy, r, c, 50)[0] for r, c in unbanned[:50])
            if big < self.min_cluster and big_all >= self.min_cluster:
                return "roomy_part_of_cluster_small"  # the cluster is big; its roomy cells few
            if big < self.min_cluster:
                return "small_cluster"
            return "near_start_only"
        if (front & reach).any():
            return "too_little_room"  # reachable frontier cells, but with room < goal_room_m
        if (front & reach_any).any():
            return "cut_off_by_clearance"  # reachable over free cells, not with block_m
        return "unknown_only_beyond_walls" if n_front else "none_left"

    @staticmethod
    def _reachable(cost, start):
        from scipy.ndimage import label
        ok = np.isfinite(cost)
        ok[start] = True
        lab, _ = label(ok, structure=np.ones((3, 3)))
        return lab == lab[start]

    def _safe(self, wanted, obs, pose):
        if self.safe_mode == "sticky":
            action = self._safe_sticky(wanted, obs, pose)
        else:
            action = super()._safe(wanted, obs, pose) if self.safe_mode == "kit" else wanted
        if action != wanted:
            self.stats["vetoes"] += 1
        return action


def _safe_sticky(self, wanted, obs, pose):
    """Candidate: the kit's `_safe`, but the turn direction a veto chose is kept for as long as
    vetoes go on, also across a vetoed FORWARD (the kit forgets it once the veto drove:
    Map-2 start 44, 'whole' variant: veto LEFT, veto FORWARD, then RIGHT into the wall)."""
    x, y, heading = pose
    body = scan_points(obs, self.config, within_m=1.2)
    c, s = math.cos(heading), math.sin(heading)
    scan = np.stack([x + c * body[:, 0] - s * body[:, 1], y + s * body[:, 0] + c * body[:, 1]], 1)
    walls = self.grid.occupied_points(x, y, 1.2)
    turn = self.toward if wanted == FORWARD else wanted
    if self.vetoed and getattr(self, "veto_turn", None) is not None:
        turn = self.veto_turn
    other = RIGHT if turn == LEFT else LEFT
    order = (FORWARD, turn, other) if wanted == FORWARD else (turn, other, FORWARD)
    runs = []
    for action in order:
        runs.append(self._clear_run(pose, action, scan, walls))
        if runs[-1] == self.horizon:
            break
    action = order[int(np.argmax(runs))]
    self.vetoed = action != wanted
    if not self.vetoed:
        self.veto_turn = None
    elif action != FORWARD:
        self.veto_turn = action
    return action


Instrumented._safe_sticky = _safe_sticky


VARIANTS = {
    # the kit's FrontierPolicy, unchanged (instrumented only); its cluster counts all frontier
    # cells since the fix this script found (variant "whole", before it landed)
    "base": {},
    # goal cells need only the planner's clearance (0.33 m), not 0.45 m
    "room33": {"goal_room_m": 0.33},
    # 0.33 + planner clearance 0.24 m (passages of ~0.5 m open): collides in narrow places
    "room33b24": {"goal_room_m": 0.33, "plan_radius_m": 0.20},
    # planner clearance 0.28 m (on a 0.1 m grid the same levels pass as with 0.33)
    "b28": {"plan_radius_m": 0.24},
    # b28 + a veto that keeps its turn direction across a vetoed FORWARD (no effect)
    "b28_sticky": {"plan_radius_m": 0.24, "safe": "sticky"},
    # b28 + veto margin 0.06 m (worse on Map-2: 4 collisions)
    "b28_m06": {"plan_radius_m": 0.24, "margin_m": 0.06},
}


# --- running ------------------------------------------------------------------------------------


def run_one(job):
    name, policy, variant, sim, i, n = job
    source, starts = map_and_starts(name, n)
    config = EnvConfig(sim=sim)
    env = ExploreEnv(source, config, sim=sim)
    if policy == "frontier":
        pol = Instrumented(env.config, **VARIANTS[variant])
    else:
        pol = make_baseline(policy, env.config)
    t = time.time()
    res = run_test_episode(env, pol, starts[i])
    env.close()
    row = {"map": name, "policy": policy, "variant": variant if policy == "frontier" else "-",
           "start": i, "explored_m2": res.row["explored_m2"], "collided": res.row["collided"],
           "steps": res.row["steps"], "free_m2": res.row["free_m2"], "secs": time.time() - t}
    if policy == "frontier":
        row.update(pol.stats)
        row["stop_step"] = pol.stop_step
        row["stop_why"] = pol.stop_why
    return row


def summarize(rows):
    groups = {}
    for r in rows:
        groups.setdefault((r["map"], r["policy"], r["variant"]), []).append(r)
    lines = []
    hdr = (f"{'map':14s} {'policy':8s} {'variant':9s} {'n':>3s} {'m2':>6s} {'[min,max]':>13s} "
           f"{'coll':>4s} {'stop@':>5s} {'veto':>5s} {'turn':>5s} {'ban_s':>5s} {'osc':>4s}  stop reasons")
    lines.append(hdr)
    for (m, p, v), rs in sorted(groups.items()):
        e = np.array([r["explored_m2"] for r in rs])
        coll = sum(bool(r["collided"]) for r in rs)
        s = f"{m:14s} {p:8s} {v:9s} {len(rs):3d} {e.mean():6.1f} [{e.min():5.1f},{e.max():5.1f}] {coll:4d}"
        if p == "frontier":
            stops = [r["stop_step"] for r in rs if r["stop_step"]]
            mean = lambda k: np.mean([r.get(k, 0) for r in rs])
            why = Counter(r["stop_why"] or "never" for r in rs)
            s += (f" {np.mean(stops) if stops else float('nan'):5.0f} {mean('vetoes'):5.1f}"
                  f" {mean('turn_steps'):5.0f} {mean('ban_stalled'):5.1f} {mean('oscillations'):4.1f}"
                  f"  {dict(why)} (stopped {len(stops)}/{len(rs)})")
        lines.append(s)
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--maps", default="all")
    ap.add_argument("--policies", default="frontier,reflex,wall")
    ap.add_argument("--variants", default="base")
    ap.add_argument("--sim", default="twin")
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    write_layouts()
    maps = list(LAYOUTS) if a.maps == "all" else a.maps.split(",")
    jobs = []
    for m in maps:
        for p in a.policies.split(","):
            for v in (a.variants.split(",") if p == "frontier" else ["-"]):
                jobs += [(m, p, v, a.sim, i, a.n) for i in range(a.n)]
    t = time.time()
    with Pool(a.workers) as pool:
        rows = pool.map(run_one, jobs, chunksize=1)
    print(summarize(rows))
    print(f"{len(jobs)} episodes in {time.time() - t:.0f} s", file=sys.stderr)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, default=float))


if __name__ == "__main__":
    main()
