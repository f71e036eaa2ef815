"""The Recorder: buffers the steps of a run and sends them to Rerun in batches.

`log_step` only copies its arguments into per-root buffers (a few microseconds); the buffers go
to Rerun with one `send_columns` call per entity at the end of each episode, every
`flush_every` steps, and on `flush()`/`close()`. A live notebook viewer therefore updates in
batches, not every step. The entity tree is described in entities.py.

A `.rrd` file is flushed to the operating system at the end of every episode (`log_episode`),
so a run killed at any moment leaves a recording that reads back (`reading.read_recording`)
to its last finished episode; only `close()` writes the footer `rerun rrd verify` checks. A
resumed run records its segment beside the first (`next_segment`: NAME-2.rrd, ...) under the
same recording id, and `join_command` is the `rerun rrd merge` that makes them one file.
"""

from __future__ import annotations

import math
import os
import shlex
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr

from explore_kit.show.recording import columns
from explore_kit.show.recording.blueprints import BLUEPRINT_NAMES, named_blueprint
from explore_kit.show.recording.entities import (CURVE_KEYS, EXPLORED_OPACITY, EXPLORED_Z_M, MAP_OCCUPIED_VALUE,
                       ROBOT_RADIUS_M, SCAN_COLOR, MapExtent, clean_root, curve_color, entity,
                       root_color, series_name)
from explore_kit.show.recording.properties import property_values, send_properties
from explore_kit.show.recording.reading import first_recording_entry


def check_recording_path(path) -> Path:
    """The `.rrd` path as a Path, or an error in one sentence before anything is written.

    Refuses a name that does not end in `.rrd`, a folder, a missing parent folder
    (FileNotFoundError) and a folder or file that cannot be written (ValueError). An existing
    file is accepted: the recording replaces it.
    """
    path = Path(path).expanduser()
    if path.suffix != ".rrd":
        raise ValueError(f"Recording path '{path}' must end in .rrd.")
    if path.is_dir():
        raise ValueError(f"Recording path '{path}' is a folder; give a file name such as run.rrd.")
    folder = path.parent
    if not folder.is_dir():
        raise FileNotFoundError(f"Cannot write recording '{path}': folder '{folder}' does not exist.")
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ValueError(f"Cannot write recording '{path}': no write permission.")
    return path


def _segment_number(path: Path, first: Path) -> int | None:
    """2 for NAME-2.rrd beside NAME.rrd, None for any other name."""
    tail = path.stem[len(first.stem) + 1:]
    if path.stem.startswith(first.stem + "-") and tail.isdigit() and not tail.startswith("0"):
        return int(tail)
    return None


def recording_id_of(path) -> str | None:
    """The recording id of a `.rrd` file (None: missing, empty or unreadable)."""
    try:
        return first_recording_entry(path).recording_id
    except Exception:  # missing, empty, cut before its first message, not a recording
        return None


def recording_segments(path) -> list[Path]:
    """NAME.rrd and the segments resumed runs wrote beside it under its recording id
    (NAME-2.rrd, NAME-3.rrd, ...), in order; [] if NAME.rrd does not exist."""
    first = Path(path)
    same = recording_id_of(first)
    if same is None:
        return []
    numbered = [(n, p) for p in first.parent.glob(f"{first.stem}-*{first.suffix}")
                if (n := _segment_number(p, first)) is not None]
    return [first] + [p for _, p in sorted(numbered) if recording_id_of(p) == same]


def next_segment(path) -> Path:
    """The file a resumed run records into when NAME.rrd exists: the first free NAME-N.rrd."""
    first, number = Path(path), 2
    while (segment := first.with_name(f"{first.stem}-{number}{first.suffix}")).exists():
        number += 1
    return segment


def join_command(path) -> str:
    """The command that joins NAME.rrd and its segments into one file, NAME-joined.rrd."""
    first = Path(path)
    joined = first.with_name(f"{first.stem}-joined{first.suffix}")
    return shlex.join(["rerun", "rrd", "merge", *map(str, recording_segments(first)), "-o", str(joined)])


@dataclass
class _RootState:
    """What the recorder keeps for one root between send_columns calls."""

    episode: int | None = None           # episode being buffered
    last_step: int = 0                   # last step logged in it
    steps_done: int = 0                  # rows of finished episodes (steps + 1 each): offset
    episode_counted: bool = False        # log_episode already added its steps to steps_done
    episode_rows: int = 0                # per-episode rows logged (fallback episode index)
    trajectory: list = field(default_factory=list)      # (x, y) of this episode so far [m]
    last_explored: bytes | None = None                  # last explored grid, one byte a cell
    map_cells: int | None = None         # rows * cols of the map logged for this root
    curve_styles: set = field(default_factory=set)
    # Rows not yet sent:
    steps: list = field(default_factory=list)
    total_steps: list = field(default_factory=list)
    poses: list = field(default_factory=list)           # (x [m], y [m], heading [rad])
    ranges: list = field(default_factory=list)          # float32 in [0, 1]
    scans: list = field(default_factory=list)           # world hits (n, 2) [m], or None
    explored_rows: list = field(default_factory=list)   # index into `steps` of each grid
    explored: list = field(default_factory=list)        # grids as bytes (0/1 per cell)
    reward_ext: list = field(default_factory=list)
    reward_int: list = field(default_factory=list)

    def pending(self) -> int:
        return len(self.steps)

    def clear_pending(self) -> None:
        for rows in (self.steps, self.total_steps, self.poses, self.ranges, self.scans,
                     self.explored_rows, self.explored, self.reward_ext, self.reward_int):
            rows.clear()


class Recorder:
    """One Rerun recording of a run: a `.rrd` file, or memory for a notebook.

    path: the `.rrd` file to write (checked before anything starts; an existing file of that
        name is replaced, but only when the first data is logged: a recorder that logs
        nothing leaves the file as it was). None keeps the data in memory until `show_in_notebook(recorder)`
        opens a viewer, which then also receives everything logged later, live.
    properties: facts about the run stored in the file (kit version, map, reward, seed,
        config, ...); dicts and lists are stored as JSON text. `kit_version` is added.
    blueprint: the layout sent with the recording: one of "default", "side_by_side", "fig5",
        "fig6", "fig7" (re-sent as roots and maps appear, so the views fit), a
        `rrb.Blueprint`, or None for Rerun's own guess.
    flush_every: send buffered steps after this many steps even within an episode.

    The recorder uses its own `rr.RecordingStream` (not Rerun's global one), so several can
    coexist. Call `close()` at the end, or use it in a `with` block.
    """

    def __init__(self, path=None, *, properties: dict | None = None,
                 application_id: str = "explore_kit", recording_id: str | None = None,
                 blueprint="default", flush_every: int = 200):
        self.path = check_recording_path(path) if path is not None else None
        if isinstance(blueprint, str) and blueprint not in BLUEPRINT_NAMES:
            raise ValueError(f"blueprint must be one of {', '.join(BLUEPRINT_NAMES)}, a "
                             f"rerun.blueprint.Blueprint or None, got {blueprint!r}.")
        if flush_every < 1:
            raise ValueError(f"flush_every must be at least 1, got {flush_every}.")
        self.properties = property_values(properties or {})
        self.flush_every = int(flush_every)
        self._blueprint = blueprint
        self._roots: dict[str, _RootState] = {}
        self._extents: dict[str, MapExtent] = {}
        self._lidar: tuple | None = None  # cos and sin of each beam, max range [m]
        self._closed = False
        self._writing = False  # the file is opened with the first data (`_open_file`)

        self._stream = rr.RecordingStream(application_id, recording_id=recording_id)
        self._stream.set_log_time_enabled(False)  # time comes from our timelines only
        send_properties(self._stream, self.properties)
        self._send_blueprint()

    # -- public logging API --

    def log_map(self, occ_map, root: str = "") -> None:
        """Log the occupancy grid (static) at `world/map`, placed in world metres, y up.

        Cell (row 0, col 0) is the top-left; the grid's lower-left corner is at
        `occ_map.origin_m`, each cell `occ_map.resolution_m` wide. Also sets up the static
        look of the explored layer, which uses the same grid.
        """
        root = clean_root(root)
        extent = MapExtent.of(occ_map)
        layout_changed = root not in self._roots or self._extents.get(root) != extent
        self._extents[root] = extent
        root = self._use(root, send_blueprint=False)
        rows, cols = occ_map.shape
        self._roots[root].map_cells = rows * cols
        cells = np.where(np.asarray(occ_map.occupied, dtype=bool), MAP_OCCUPIED_VALUE, 0).astype(np.uint8)
        grid = rr.components.ImageFormat(width=cols, height=rows, color_model="L", channel_datatype="U8")
        corner = [extent.x_m, extent.y_m]
        log = self._stream.log
        log(entity(root, "world"), rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        # GridMap draws image row 0 at the top (largest y), as OccupancyMap stores it.
        log(entity(root, "world/map"), rr.GridMap(
            data=cells.tobytes(), format=grid, cell_size=occ_map.resolution_m,
            translation=[*corner, 0.0], colormap=rr.components.Colormap.RvizMap, draw_order=0.0),
            static=True)
        log(entity(root, "world/explored"), rr.GridMap.from_fields(
            format=grid, cell_size=occ_map.resolution_m, translation=[*corner, EXPLORED_Z_M],
            colormap=rr.components.Colormap.RvizCostmap, opacity=EXPLORED_OPACITY, draw_order=1.0),
            static=True)
        if layout_changed:
            self._send_blueprint()

    def set_lidar(self, beam_angles_rad, max_range_m: float) -> None:
        """Tell the recorder the LiDAR's beam angles [rad, robot frame] and range [m].

        Then `log_step(scan_xy=None, ...)` works: the hits are computed from the ranges of a
        whole batch at once, in the robot frame. For ExploreEnv:
        `set_lidar(env.world.beam_angles, env.config.max_range_m)`.
        """
        angles = np.asarray(beam_angles_rad, dtype=np.float64)
        self._lidar = (np.cos(angles).astype(np.float32), np.sin(angles).astype(np.float32),
                       float(max_range_m))

    def log_step(self, *, episode: int, step: int, pose, ranges, scan_xy, explored,
                 reward_extrinsic: float, reward_intrinsic: float, root: str = "") -> None:
        """Buffer one step: pose (x [m], y [m], heading [rad]), the 200 ranges in [0, 1], the
        scan hits (n, 2) in world metres (or None: computed from the ranges, see `set_lidar`),
        the explored bool grid (same shape as the map, or None: unchanged) and the step's
        rewards. A new `episode` (or a step number going back) starts a new path.

        The arrays are copied, so the caller may reuse or mutate them (the env's explored grid
        is updated in place). Call `log_map` for the root first: it places the explored layer.
        The scan is stored in the robot frame at `world/robot/scan`. Data is sent in batches.
        """
        state = self._roots.get(root)
        if state is None or self._closed:  # first use of this root (or a closed recorder)
            root = self._use(root)
            state = self._roots[root]
        episode, step = int(episode), int(step)
        if state.episode != episode or step < state.last_step:
            self._start_episode(root, state, episode)
        state.last_step = step
        x, y, heading = float(pose[0]), float(pose[1]), float(pose[2])
        row = len(state.steps)
        state.steps.append(step)
        state.total_steps.append(state.steps_done + step)
        state.poses.append((x, y, heading))
        state.trajectory.append((x, y))
        state.ranges.append(np.array(ranges, dtype=np.float32))
        if scan_xy is None and self._lidar is None:
            raise ValueError("log_step got scan_xy=None; pass the hits (env.scan_points()) "
                             "or call set_lidar(beam_angles_rad, max_range_m) first.")
        state.scans.append(None if scan_xy is None else np.array(scan_xy, dtype=np.float64).reshape(-1, 2))
        state.reward_ext.append(float(reward_extrinsic))
        state.reward_int.append(float(reward_intrinsic))
        if explored is not None:
            cells = np.asarray(explored, dtype=bool).tobytes()  # a copy; compares fast
            if state.map_cells is not None and len(cells) != state.map_cells:
                raise ValueError(f"explored has {len(cells)} cells but the map logged for root "
                                 f"'{root}' has {state.map_cells}; pass env.coverage.explored.")
            if cells != state.last_explored:
                state.last_explored = cells
                state.explored_rows.append(row)
                state.explored.append(cells)
        if row + 1 >= self.flush_every:
            self._send_steps(root, state)

    def log_episode(self, row: dict, root: str = "") -> None:
        """Log one per-episode row (the CSV row) as `curves/<key>` on the `episode` timeline.

        Keys of CURVE_KEYS that are missing, not numbers, or NaN are skipped. The episode index
        is row["episode"] (else the count of rows logged for this root). Call it after the
        episode's `log_step` calls (if any): it sends them, and row["steps"] advances
        `total_step` also for episodes whose steps were not logged. A `.rrd` file then holds
        the whole episode (flushed, waited for), so a kill after this call loses none of it.
        """
        root = self._use(root)
        state = self._roots[root]
        self._send_steps(root, state)
        episode = _finite(row.get("episode"))
        episode = int(episode) if episode is not None else state.episode_rows
        state.episode_rows += 1
        steps = _finite(row.get("steps"))
        current = episode == state.episode and not state.episode_counted
        if steps is not None:
            steps = max(int(steps), 0)
            if current:  # never below what was logged, so rows cannot overlap the next episode
                steps = max(steps, state.last_step)
            last_total = state.steps_done + steps       # total_step of the episode's last step
            state.steps_done += steps + 1               # its rows: the reset and steps 1..N
            if current:
                state.episode_counted = True
        else:  # length unknown: _start_episode counts the logged rows later
            last_total = state.steps_done + (state.last_step if current else 0)
        self._stream.reset_time()
        self._stream.set_time("episode", sequence=episode)
        self._stream.set_time("total_step", sequence=last_total)
        for key in CURVE_KEYS:
            value = _finite(row.get(key))
            if value is None:
                continue
            path = entity(root, f"curves/{key}")
            if key not in state.curve_styles:
                state.curve_styles.add(key)
                self._stream.log(path, rr.SeriesLines(colors=curve_color(root, key), widths=2.0,
                                                      names=series_name(root, key)), static=True)
            self._stream.log(path, rr.Scalars(value))
        self._stream.reset_time()
        if self._writing:
            self._stream.flush()  # blocks until the episode is in the file

    def flush(self) -> None:
        """Send every buffered step to Rerun and wait until it reached the file or viewer."""
        self._check_open()
        for root, state in self._roots.items():
            self._send_steps(root, state)
        self._stream.flush()

    def close(self) -> None:
        """Send what is buffered and finish the `.rrd` file. Safe to call twice.

        A memory recorder keeps its data, so `show_in_notebook` still works after close().
        """
        if self._closed:
            return
        self.flush()
        if self._writing:
            self._stream.disconnect()  # writes the file's footer
        self._closed = True

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        """Whether `close()` was called."""
        return self._closed

    @property
    def roots(self) -> tuple[str, ...]:
        """Roots used so far, in the order they appeared."""
        return tuple(self._roots)

    @property
    def stream(self) -> rr.RecordingStream:
        """The underlying `rr.RecordingStream`, for logging extra entities yourself (the
        `.rrd` file is opened now, if it was not yet)."""
        self._open_file()
        return self._stream

    def blueprint(self, viewer_px=None):
        """The blueprint this recorder sends (resolved for the roots and maps seen so far).

        `viewer_px` (width, height) [px] fits a named blueprint's map cameras to a notebook
        viewer of that size (default: Rerun's 640 x 480).
        """
        if isinstance(self._blueprint, str):
            return named_blueprint(self._blueprint, self.roots or ("",), self._extents, viewer_px)
        return self._blueprint

    # -- internals --

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("This Recorder is closed; create a new one to record more.")

    def _open_file(self) -> None:
        """Open (create or truncate) the `.rrd` file, once, when the first data is logged.

        Until then the file is not touched: a command refused after making its recorder (a
        missing map or policy, a complete run, a folder locked by another process) leaves an
        existing recording as it was. What was sent before (properties, blueprint) waits in
        the stream's buffer and goes to the file first.
        """
        if self.path is not None and not self._writing:
            self._stream.save(self.path)
            self._writing = True

    def _use(self, root: str, send_blueprint: bool = True) -> str:
        """Validate `root` and register it; a new root re-sends a named blueprint."""
        self._check_open()
        self._open_file()
        root = clean_root(root)
        if root not in self._roots:
            self._roots[root] = _RootState()
            self._log_static_styles(root)
            if send_blueprint:
                self._send_blueprint()
        return root

    def _send_blueprint(self) -> None:
        blueprint = self.blueprint()
        if blueprint is not None:
            self._stream.send_blueprint(blueprint, make_active=True, make_default=True)

    def _log_static_styles(self, root: str) -> None:
        """Colours, sizes and the robot's body (robot frame): logged once, static."""
        color = root_color(root)
        log = self._stream.log
        log(entity(root, "world/robot"), rr.Cylinders3D(
            lengths=[0.1], radii=[ROBOT_RADIUS_M], centers=[[0.0, 0.0, 0.05]], colors=[color],
            fill_mode="solid"), static=True)
        log(entity(root, "world/robot"), rr.Arrows3D(
            origins=[[0.0, 0.0, 0.11]], vectors=[[ROBOT_RADIUS_M * 1.8, 0.0, 0.0]],
            colors=[(20, 20, 20)], radii=0.03), static=True)
        log(entity(root, "world/robot/scan"), rr.Points3D.from_fields(colors=[SCAN_COLOR], radii=0.04),
            static=True)
        log(entity(root, "world/trajectory"), rr.LineStrips3D.from_fields(colors=[color], radii=0.03),
            static=True)
        # BarChart.from_fields(color=...) fails without values in 0.41: log the component alone.
        log(entity(root, "scan/ranges"),
            [rr.components.ColorBatch([color]).described(rr.BarChart.descriptor_color())], static=True)
        for kind in ("extrinsic", "intrinsic"):
            # MinMax: zoomed out, a -100 stays -100 instead of being averaged with its neighbours.
            log(entity(root, f"rewards/{kind}"), rr.SeriesLines(
                colors=curve_color(root, f"reward_{kind}"), names=series_name(root, f"reward {kind}"),
                aggregation_policy="MinMax"), static=True)

    def _start_episode(self, root: str, state: _RootState, episode: int) -> None:
        """Send the previous episode's steps and reset the path and explored memory."""
        self._send_steps(root, state)
        if state.episode is not None and not state.episode_counted:
            state.steps_done += state.last_step + 1  # no row told us its length: its rows
        state.episode = episode
        state.episode_counted = False
        state.last_step = 0
        state.trajectory.clear()
        state.last_explored = None

    def _send_steps(self, root: str, state: _RootState) -> None:
        """Send the buffered steps of one root: one send_columns call per entity."""
        n = state.pending()
        if n == 0:
            return
        steps = np.asarray(state.steps, dtype=np.int64)
        total_steps = np.asarray(state.total_steps, dtype=np.int64)
        times = columns.time_columns(state.episode, steps, total_steps)
        send = self._stream.send_columns
        send(entity(root, "world/robot"), times, columns.robot_columns(np.asarray(state.poses)))
        hits, counts = columns.scan_hits_robot_frame(state.scans, state.poses, state.ranges, self._lidar)
        send(entity(root, "world/robot/scan"), times, columns.scan_columns(hits, counts))
        send(entity(root, "world/trajectory"), times, columns.trajectory_columns(state.trajectory, n))
        send(entity(root, "scan/ranges"), times, columns.ranges_columns(state.ranges))
        for kind, rewards in (("extrinsic", state.reward_ext), ("intrinsic", state.reward_int)):
            send(entity(root, f"rewards/{kind}"), times, rr.Scalars.columns(scalars=np.asarray(rewards)))
        if state.explored:
            rows = np.asarray(state.explored_rows)
            send(entity(root, "world/explored"),
                 columns.time_columns(state.episode, steps[rows], total_steps[rows]),
                 columns.explored_columns(state.explored))
        state.clear_pending()


def _finite(value) -> float | None:
    """`value` as a float if it is a finite real number, else None."""
    if isinstance(value, bool) or value is None:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None
