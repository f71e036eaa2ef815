"""The twin's compiled step: K robots moved, scanned, checked and their explored cells marked
in one @njit(cache=True) call (no fastmath: the same seed gives the same bits everywhere).

Everything is float64 like the numpy originals it reproduces, except where those use float32
(the scan's ranges, the coverage samples), which it follows operation by operation:
* the LiDAR: explore_kit.world.lidar_grid.GridLidar.march, one beam at a time: the first
  crossing of a vertical and of a horizontal grid line into a wall (the same thresholds
  arrays, `_crossing_thresholds`), the same float64 expressions, the same float32 ranges;
* the explored cells: explore_kit.world.coverage.CoverageGrid.update, its float32 samples
  every half cell along each beam, pulled back onto the hit, floor to a cell, clipped;
* the footprint: the body box (RobotSpec length x width, centred on the axle, 0.06 m ahead
  of the reported centre of mass) against every wall cell near it (the one-cell frame around
  the grid included): in collision when the gap between the two rectangles is at most the
  contact margin, or a corner of the wall mesh lies within the (larger) corner margin of
  the box (the distances at which pybullet's contact test fires, identified).
Maps are concatenated: robot i uses map `robot_map[i]`; per-map scalars in `map_f`/`map_i`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from explore_kit.world.twin.motion import control_step

# map_f columns (float64 per map)
MF_OX, MF_OY, MF_RES, MF_RANGE_CELLS = range(4)
# map_i columns (int64 per map)
(MI_ROWS, MI_COLS, MI_LINES0, MI_LINES1, MI_THR_OFF, MI_GRID_OFF, MI_NCROSS, MI_VERT_OFF,
 MI_DIST_OFF, MI_JUMPS) = range(10)
N_MAP_I = 10

SKIP_CELLS_LESS = 2
"""A beam at a point whose framed-grid cell lies r cells (chessboard) from the nearest wall cell
jumps over its next r - SKIP_CELLS_LESS cells of travel: the point is at least r - 1 cells
from every wall cell, and a crossing that can hit (a wall face or its extension past a
corner, under 0.5 cells) lies within 0.5 cells of one. Those crossings are not visited, so
the first hit, and its bits, are those of the full march (range_libc's ray marching, made
exact)."""

JUMP_WHEN_MEAN_DISTANCE = 10.0
"""Beams jump on a map whose free cells lie this far [cells] from a wall on average; on the
others they visit every crossing and look nothing up (the march then costs what it cost
before jumps existed). Measured, 64 robots, random actions, one core: real/depot (0.05 m
cells, 20.9 on average) 1.56-2.1 times the steps per second with jumps; with jumps forced on,
Map-1 (0.25 m cells, 2.0) 0.7-0.8 times, real/tb3_sandbox (0.05 m cells, 5.3) 0.74-0.78 times:
there the look-ups cost more than the jumps save."""

LOOKUP_EVERY_CELLS = 6.0
"""Where the wall is too near to jump, the beam looks the distance up again after this
much travel [cells] (looking up every cell costs more than it saves on coarse maps)."""


@njit(cache=True)
def chessboard_distance(wall):
    """uint8 (rows, cols): each cell's chessboard distance [cells] to the nearest True cell
    of `wall` (0 on one), capped at 255; two raster passes (exact for this metric)."""
    rows, cols = wall.shape
    d = np.empty((rows, cols), dtype=np.int64)
    big = rows + cols + 255
    for r in range(rows):
        for c in range(cols):
            d[r, c] = 0 if wall[r, c] else big
    for r in range(rows):
        for c in range(cols):
            v = d[r, c]
            if r > 0:
                v = min(v, d[r - 1, c] + 1)
                if c > 0:
                    v = min(v, d[r - 1, c - 1] + 1)
                if c < cols - 1:
                    v = min(v, d[r - 1, c + 1] + 1)
            if c > 0:
                v = min(v, d[r, c - 1] + 1)
            d[r, c] = v
    for r in range(rows - 1, -1, -1):
        for c in range(cols - 1, -1, -1):
            v = d[r, c]
            if r < rows - 1:
                v = min(v, d[r + 1, c] + 1)
                if c > 0:
                    v = min(v, d[r + 1, c - 1] + 1)
                if c < cols - 1:
                    v = min(v, d[r + 1, c + 1] + 1)
            if c < cols - 1:
                v = min(v, d[r, c + 1] + 1)
            d[r, c] = v
    out = np.empty((rows, cols), dtype=np.uint8)
    for r in range(rows):
        for c in range(cols):
            out[r, c] = min(d[r, c], 255)
    return out


@njit(cache=True)
def _axis(a0, b0, da, db, line_stride, axis, size, range_cells):
    """GridLidar._axis for one beam and one axis: (t0, step_t, b_first, step_b, base,
    step_i) of its crossings k = 0, 1, ...: crossing k lies at t0 + step_t k along the beam
    [cells], at b_first + step_b k across; t0 is inf if the beam crosses no line in range."""
    up = da > 0
    sign = 1.0 if up else -1.0
    first = np.floor(a0) + (1.0 if up else 0.0)
    ada = abs(da)
    t0 = np.inf
    if ada != 0.0:
        t0 = (first - a0) * sign / ada
        if not (t0 <= range_cells + 1.0):
            t0 = np.inf
    step_t = 1.0 / max(ada, 1.0 / (range_cells + 2.0))
    b_first = b0 + (t0 if t0 < np.inf else 0.0) * db
    base = (axis * 2 + (0 if up else 1)) * size + line_stride * first
    return t0, step_t, b_first, step_t * db, base, line_stride * sign


@njit(cache=True)
def _jump(t_to, t0, step_t, k, line, step_line, n_cross):
    """One axis of a beam moved on to its last crossing before travel `t_to` [cells] (never
    back): (k, k as a float, the line's flat index part, the crossing's travel; inf past
    n_cross), the same values the march would reach crossing by crossing."""
    k_to = min(max(int(np.floor((t_to - t0) / step_t)), k), n_cross)
    line += step_line * (k_to - k)
    kf = float(k_to)
    return k_to, kf, line, (t0 + step_t * kf if k_to < n_cross else np.inf)


@njit(cache=True)
def cast(x, y, heading, cos_a, sin_a, m, map_f, map_i, low, high, dist, out_ranges, out_graze):
    """The scan from (x, y, heading) on map m into out_ranges (float32 ranges / max range)
    and out_graze (True: the beam's hit is a face's extension past a wall corner).

    GridLidar.march's crossings and rules, visited in order along each beam (Amanatides-Woo)
    so a beam stops at its first hit; a tie between a vertical and a horizontal crossing
    goes to the vertical one, as there. Where the framed grid's chessboard distance `dist`
    (uint8, rows counted up from the bottom) says no wall is near, the beam jumps over
    crossings that cannot hit (SKIP_CELLS_LESS). Beam directions: the fan (cos_a, sin_a)
    rotated by the heading."""
    res = map_f[m, MF_RES]
    range_cells = map_f[m, MF_RANGE_CELLS]
    u0 = (x - map_f[m, MF_OX]) / res + 1.0
    v0 = (y - map_f[m, MF_OY]) / res + 1.0
    n_lines_cols = map_i[m, MI_LINES1]
    size = map_i[m, MI_LINES0] * map_i[m, MI_LINES1]
    last = size * 4 - 1
    thr_off = map_i[m, MI_THR_OFF]
    n_cross = map_i[m, MI_NCROSS]
    dist_off = map_i[m, MI_DIST_OFF]
    framed_cols = map_i[m, MI_COLS] + 2
    framed_rows = map_i[m, MI_ROWS] + 2
    ch = np.cos(heading)
    sh = np.sin(heading)
    for j in range(cos_a.shape[0]):
        dx = cos_a[j] * ch - sin_a[j] * sh
        dy = sin_a[j] * ch + cos_a[j] * sh
        t0u, stu, bu, sbu, baseu, siu = _axis(u0, v0, dx, dy, 1.0, 0, size, range_cells)
        t0v, stv, bv, sbv, basev, siv = _axis(v0, u0, dy, dx, float(n_lines_cols), 1, size,
                                              range_cells)
        # Crossing k's flat index, cell * stride + base + step_i * k in float64 there, is an
        # exact integer (every term is one, far below 2**53): kept as an int, the line's part
        # stepped by step_i; k kept as a float too (exact).
        line_u = int(baseu)
        line_v = int(basev)
        step_line_u = int(siu)
        step_line_v = int(siv)
        ku = 0
        kv = 0
        kuf = 0.0
        kvf = 0.0
        best = np.inf
        graze = False
        tu = t0u if n_cross > 0 else np.inf
        tv = t0v if n_cross > 0 else np.inf
        # The march stops to look the wall distance up at travel `limit` [cells]: at the first
        # crossing on a map where beams jump, else only at the range (no look-up at all).
        limit = 0.0 if map_i[m, MI_JUMPS] else range_cells
        while True:
            # The nearer crossing (ties: the vertical line's).
            take_u = tu <= tv
            t = tu if take_u else tv
            if not (t < limit):
                if not (t < range_cells):
                    break
                # The wall distance at this crossing's point: far from walls, jump.
                pu = min(max(int(np.floor(u0 + dx * t)), 0), framed_cols - 1)
                pv = min(max(int(np.floor(v0 + dy * t)), 0), framed_rows - 1)
                r = int(dist[dist_off + pv * framed_cols + pu])
                if r <= SKIP_CELLS_LESS:
                    limit = min(t + LOOKUP_EVERY_CELLS, range_cells)
                else:
                    t_to = t + (r - SKIP_CELLS_LESS)
                    if tu < t_to:
                        ku, kuf, line_u, tu = _jump(t_to, t0u, stu, ku, line_u, step_line_u, n_cross)
                    if tv < t_to:
                        kv, kvf, line_v, tv = _jump(t_to, t0v, stv, kv, line_v, step_line_v, n_cross)
                    limit = min(t_to, range_cells)
                    continue
            if take_u:
                b = bu + sbu * kuf
                cell = np.floor(b)
                idx = int(cell) * n_lines_cols + line_u
                ku += 1
                kuf += 1.0
                line_u += step_line_u
                tu = t0u + stu * kuf if ku < n_cross else np.inf
            else:
                b = bv + sbv * kvf
                cell = np.floor(b)
                idx = int(cell) + line_v
                kv += 1
                kvf += 1.0
                line_v += step_line_v
                tv = t0v + stv * kvf if kv < n_cross else np.inf
            frac = b - cell
            # Clipped, so unsigned: indexes without the negative-index wrap.
            idx = np.uint64(thr_off + (0 if idx < 0 else (last if idx > last else idx)))
            lo = low[idx]
            if frac <= lo or frac >= high[idx]:
                best = t
                graze = lo < 1.5
                break
        out_graze[j] = graze
        out_ranges[j] = np.float32(min(best, range_cells) / range_cells)


@njit(cache=True)
def footprint_hits(x, y, heading, m, map_f, map_i, grid, vertex, half_len, half_wid, axle,
                   margin, vertex_margin):
    """True if the body box of a robot whose centre of mass is at (x, y, heading) comes
    within `margin` [m] of a wall cell of map m (cells outside the grid count as wall), or
    within `vertex_margin` [m] of a corner of the wall mesh (`vertex`: the corners of the
    merged wall rectangles sim.build_walls builds, on the framed grid's points)."""
    res = map_f[m, MF_RES]
    ox = map_f[m, MF_OX]
    oy = map_f[m, MF_OY]
    rows = map_i[m, MI_ROWS]
    cols = map_i[m, MI_COLS]
    off = map_i[m, MI_GRID_OFF]
    c = np.cos(heading)
    s = np.sin(heading)
    bx = x + axle * c
    by = y + axle * s
    ex = half_len * abs(c) + half_wid * abs(s)
    ey = half_len * abs(s) + half_wid * abs(c)
    c0 = int(np.floor((bx - ex - margin - ox) / res)) - 1
    c1 = int(np.floor((bx + ex + margin - ox) / res)) + 1
    r0 = int(np.floor((by - ey - margin - oy) / res)) - 1  # rows counted up from the bottom
    r1 = int(np.floor((by + ey + margin - oy) / res)) + 1
    h = 0.5 * res
    for ru in range(r0, r1 + 1):
        for cc in range(c0, c1 + 1):
            if 0 <= ru < rows and 0 <= cc < cols:
                if not grid[off + (rows - 1 - ru) * cols + cc]:
                    continue
            elif ru < -1 or ru > rows or cc < -1 or cc > cols:
                continue  # beyond the one-cell frame: nothing there
            wx = ox + (cc + 0.5) * res
            wy = oy + (ru + 0.5) * res
            if _rect_gap(bx, by, c, s, half_len, half_wid, wx, wy, h) <= margin:
                return True
    # Mesh corners near the body: point (pu, pv) of the framed grid at cell corner (pu-1, pv-1).
    voff = map_i[m, MI_VERT_OFF]
    n_pu = cols + 3
    for pv in range(max(r0 + 1, 0), min(r1 + 2, rows + 2) + 1):
        for pu in range(max(c0 + 1, 0), min(c1 + 2, cols + 2) + 1):
            if not vertex[voff + pv * n_pu + pu]:
                continue
            dx = ox + (pu - 1) * res - bx
            dy = oy + (pv - 1) * res - by
            du = abs(c * dx + s * dy) - half_len
            dv = abs(-s * dx + c * dy) - half_wid
            if np.hypot(max(du, 0.0), max(dv, 0.0)) <= vertex_margin:
                return True
    return False


@njit(cache=True)
def _rect_gap(bx, by, c, s, a, b, wx, wy, h):
    """Gap [m] between the box (centre bx, by; axes c, s; half sides a, b) and the square
    cell (centre wx, wy; half side h): 0 if they overlap (maps.OccupancyMap.body_gap)."""
    dx = wx - bx
    dy = wy - by
    u = c * dx + s * dy
    v = -s * dx + c * dy
    ac = abs(c)
    as_ = abs(s)
    if (abs(u) < a + h * (ac + as_) and abs(v) < b + h * (ac + as_)
            and abs(dx) < h + a * ac + b * as_ and abs(dy) < h + a * as_ + b * ac):
        return 0.0
    gap = np.inf
    for sx in (-h, h):
        for sy in (-h, h):
            cu = c * (dx + sx) + s * (dy + sy)
            cv = -s * (dx + sx) + c * (dy + sy)
            g = np.hypot(max(abs(cu) - a, 0.0), max(abs(cv) - b, 0.0))
            gap = min(gap, g)
    for pa in (-a, a):
        for pb in (-b, b):
            px = bx + c * pa - s * pb
            py = by + s * pa + c * pb
            g = np.hypot(max(abs(px - wx) - h, 0.0), max(abs(py - wy) - h, 0.0))
            gap = min(gap, g)
    return gap


@njit(cache=True)
def mark_seen(x, y, heading, cos_a, sin_a, samples, ranges, max_range_m, m, map_f, map_i,
              free, seen, seen_off, cells):
    """CoverageGrid.update for one scan, sample by sample: mark the cells its samples fall
    in (the float32 samples every half cell, those past the hit pulled back onto it, floor,
    clipped into the grid); returns how many free cells were newly seen. cells: uint32
    scratch, at least as long as samples.

    Per beam, first every sample's cell (a loop without branches, which the compiler
    vectorises: float32 lanes, 32-bit cells), then the marks (without branches either: the
    cell changes every sample or two, unpredictably)."""
    res = map_f[m, MF_RES]
    rows = map_i[m, MI_ROWS]
    cols = map_i[m, MI_COLS]
    goff = map_i[m, MI_GRID_OFF]
    ch = np.cos(heading)
    sh = np.sin(heading)
    scale = np.float32(max_range_m / res)
    u_base = np.float32((x - map_f[m, MF_OX]) / res)
    v_base = np.float32((y - map_f[m, MF_OY]) / res)
    n_samples = samples.shape[0]
    cols32 = np.int32(cols)
    top32 = np.int32(rows - 1)
    last_col32 = np.int32(cols - 1)
    zero32 = np.int32(0)
    free_m = free[goff:goff + rows * cols]
    seen_m = seen[seen_off:seen_off + rows * cols]
    new = 0
    for j in range(cos_a.shape[0]):
        dir_x = np.float32(cos_a[j] * ch - sin_a[j] * sh)
        dir_y = np.float32(sin_a[j] * ch + cos_a[j] * sh)
        reach_max = ranges[j] * scale
        # Samples before the hit, then the hit itself once (every later sample is on it).
        # Sample q sits at 0.25 + 0.5 q cells (exact in float32): n of them lie before the hit.
        n = min(max(int(np.ceil((np.float64(reach_max) - 0.25) * 2.0)), 0), n_samples)
        while n > 0 and samples[n - 1] >= reach_max:
            n -= 1
        while n < n_samples and samples[n] < reach_max:
            n += 1
        n_marks = n + 1 if n < n_samples else n
        # Sample q's reach: samples[q] before the hit (q < n), the hit at q >= n. Whole
        # vectors of 8 (the samples past n_marks fill scratch only: no scalar remainder).
        for q in range(min((n_marks + 7) // 8 * 8, n_samples)):
            reach = min(samples[q], reach_max)
            col = np.int32(np.floor(u_base + dir_x * reach))
            row_up = np.int32(np.floor(v_base + dir_y * reach))
            col = min(max(col, zero32), last_col32)  # outside only a hit, by rounding
            row = min(max(top32 - row_up, zero32), top32)
            cells[q] = np.uint32(row * cols32 + col)
        for q in range(n_marks):
            cell = cells[q]  # unsigned: indexes without the negative-index wrap
            new += free_m[cell] & ~seen_m[cell]
            seen_m[cell] = True
    return new


@njit(cache=True)
def step_robots(states, actions, active, robot_map, seen_off, map_f, map_i, low, high, dist, grid,
                vertex, free, seen, n_seen, angles, cos_a, sin_a, samples, motion_par, wheel_speed,
                dt, n_sub, max_range_m, half_len, half_wid, axle, margin, vertex_margin, ranges, grazes,
                collided):
    """One env step of every active robot (action -1: no motion, as after a reset): motion
    (`motion.control_step`), the footprint test, the scan (into ranges, grazes) and the
    explored cells (seen, n_seen)."""
    cells = np.empty(samples.shape[0], dtype=np.uint32)  # mark_seen's scratch
    for i in range(states.shape[0]):
        if not active[i]:
            continue
        s = states[i]
        if actions[i] >= 0:
            control_step(s, actions[i], wheel_speed, motion_par, dt, n_sub)
        m = robot_map[i]
        collided[i] = footprint_hits(s[0], s[1], s[2], m, map_f, map_i, grid, vertex, half_len,
                                     half_wid, axle, margin, vertex_margin)
        cast(s[0], s[1], s[2], cos_a, sin_a, m, map_f, map_i, low, high, dist, ranges[i], grazes[i])
        n_seen[i] += mark_seen(s[0], s[1], s[2], cos_a, sin_a, samples, ranges[i],
                               max_range_m, m, map_f, map_i, free, seen, seen_off[i], cells)
