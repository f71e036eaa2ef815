"""Rerun recordings of exploration runs: one entity tree, three timelines, blueprints, `.rrd` files.

A `Recorder` writes one recording per run (a `.rrd` file, or memory for a notebook). Every
entity lives under an optional root, so two policies fit side by side in one recording
("curiosity/world/map", "extrinsic/world/map"); with root "" the paths are as below.

| entity                                | archetype                            | logged            |
|---------------------------------------|--------------------------------------|-------------------|
| `world/map`                           | GridMap (static)                     | `log_map`         |
| `world/explored`                      | GridMap, only when the cells change  | `log_step`        |
| `world/robot`                         | Transform3D + static body and arrow  | `log_step`        |
| `world/scan`                          | Points3D (z = 5 cm), world frame     | `log_step`        |
| `world/trajectory`                    | LineStrips3D, path of this episode   | `log_step`        |
| `scan/ranges`                         | BarChart, 200 ranges in [0, 1]       | `log_step`        |
| `rewards/extrinsic`, `rewards/intrinsic` | Scalars, reward of each step      | `log_step`        |
| `curves/<key>`                        | Scalars, one value per episode       | `log_episode`     |

Why 3D archetypes in a 2D task: Rerun 0.41 has `GridMap`, but it is drawn as a plane in a 3D
scene; a Rerun 2D view draws y downwards and does not show a GridMap. So the map view is a
`Spatial3DView` looking straight down, and the scan, path and robot are Points3D,
LineStrips3D and a Transform3D at small heights above the map (z in metres), with y up.

Timelines (all sequences):
- `episode`: the episode index. Scrub it to see the end of each episode (its whole path and
  explored area); the per-episode curves live here.
- `step`: the step within its episode (0 is the reset). Handy for queries ("step 50 of every
  episode"); scrubbing it mixes episodes, because every episode has a step 50.
- `total_step`: rows since the start of the run of this root (episode offset + step), used to
  replay a run from start to end. An episode of N steps has N + 1 rows (the reset at step 0,
  then steps 1..N), so the next episode's offset is N + 1 higher and total_step is strictly
  increasing: the reset of an episode never shares a time with the last step of the previous
  one. Episodes whose steps were not logged (training's `record_every`) still advance it, by
  the `steps` of their `log_episode` row. Curves carry it too (at the last step of their
  episode), so they also show when this timeline is selected.

Speed: `log_step` only copies its arguments into buffers (a few microseconds); the buffers go
to Rerun with one `send_columns` call per entity at the end of each episode, every
`flush_every` steps, and on `flush()`/`close()`. A live notebook viewer therefore updates in
batches, not every step.
"""

from __future__ import annotations

import functools
import json
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa


def _prefer_local_viewer_assets() -> None:
    """Make the notebook viewer load its code from the installed package (works offline).

    `rerun_notebook` reads RERUN_NOTEBOOK_ASSET once, when it is first imported; without
    "serve-local" it fetches the viewer from the internet. Set here, before any import of it.
    """
    os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "serve-local")


_prefer_local_viewer_assets()

import rerun as rr  # noqa: E402  (after the environment variable above)
import rerun.blueprint as rrb  # noqa: E402

__all__ = [
    "CURVE_KEYS", "Recorder", "check_recording_path", "default_blueprint", "figure_blueprint",
    "side_by_side_blueprint", "named_blueprint", "show_in_notebook", "read_recording",
    "recording_properties", "entity_paths", "roots_in", "camera_height_m",
]

CURVE_KEYS = ("steps", "return_extrinsic", "return_intrinsic", "mean_intrinsic", "coverage",
              "coverage_m2", "epsilon", "loss_q", "loss_forward")
"""Keys of a per-episode CSV row that `log_episode` turns into `curves/<key>`."""

PROPERTY_NAME = "explore_kit"
"""Recording property under which the run's facts (version, map, seed, config) are stored."""

TIMELINES = ("episode", "step", "total_step")

# Drawing constants; heights keep layers apart in the 3D view [m].
EXPLORED_Z_M = 0.01
TRAJECTORY_Z_M = 0.03
SCAN_Z_M = 0.05
ROBOT_RADIUS_M = 0.2          # drawing size only
TRAJECTORY_KEEP = 8           # last steps of a path kept point by point
TRAJECTORY_STRIDE = 4         # older path points: every 4th
MAP_OCCUPIED_VALUE = 100      # RViz map colormap: 0 white (free), 100 black (wall)
EXPLORED_VALUE = 12           # RViz costmap colormap: 0 transparent, 12 blue
EXPLORED_OPACITY = 0.45

ROOT_COLORS = {"": (31, 119, 180), "curiosity": (31, 119, 180), "extrinsic": (255, 127, 14)}
"""Series colours per root, as in the paper: blue for curiosity, orange for extrinsic only."""
_OTHER_COLORS = ((44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75))


# --- paths and checks ---------------------------------------------------------------------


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


def _clean_root(root: str) -> str:
    """A root such as "curiosity" without surrounding slashes ("" for none)."""
    if not isinstance(root, str):
        raise TypeError(f"root must be a string such as 'curiosity', got {root!r}.")
    return root.strip("/")


def _entity(root: str, sub: str) -> str:
    """Entity path of `sub` (e.g. "world/map") under `root`."""
    return f"/{root}/{sub}" if root else f"/{sub}"


def _root_color(root: str) -> tuple[int, int, int]:
    """A stable colour for a root: the paper's blue/orange, else one from a small palette."""
    if root in ROOT_COLORS:
        return ROOT_COLORS[root]
    return _OTHER_COLORS[sum(root.encode()) % len(_OTHER_COLORS)]


def _tint(color, amount: float = 0.45) -> tuple[int, int, int]:
    """`color` moved towards white by `amount` (0..1), for a second series of the same root."""
    return tuple(int(c + (255 - c) * amount) for c in color)


# --- map geometry -------------------------------------------------------------------------


@dataclass(frozen=True)
class MapExtent:
    """Where a map lies in the world: lower-left corner and size [m]."""

    x_m: float
    y_m: float
    width_m: float
    height_m: float

    @classmethod
    def of(cls, occ_map) -> "MapExtent":
        """Extent of an OccupancyMap (anything with .shape, .resolution_m, .origin_m)."""
        rows, cols = occ_map.shape
        return cls(float(occ_map.origin_m[0]), float(occ_map.origin_m[1]),
                   cols * float(occ_map.resolution_m), rows * float(occ_map.resolution_m))

    @property
    def center_m(self) -> tuple[float, float]:
        return self.x_m + self.width_m / 2, self.y_m + self.height_m / 2


def _grid_format(rows: int, cols: int) -> rr.components.ImageFormat:
    """Image format of a one-byte-per-cell grid."""
    return rr.components.ImageFormat(width=cols, height=rows, color_model="L", channel_datatype="U8")


# --- arrow columns (fast paths for send_columns) ------------------------------------------


def _offsets(lengths: np.ndarray) -> pa.Array:
    """Arrow list offsets (int32) for rows of the given lengths."""
    offsets = np.zeros(len(lengths) + 1, dtype=np.int32)
    np.cumsum(lengths, out=offsets[1:])
    return pa.array(offsets)


def _blob_rows(rows_u8: np.ndarray) -> pa.Array:
    """One image buffer (list of bytes) per row of a (n, k) uint8 array."""
    n, k = rows_u8.shape
    return pa.ListArray.from_arrays(_offsets(np.full(n, k)), pa.array(rows_u8.reshape(-1)),
                                    type=rr.components.ImageBufferBatch._ARROW_DATATYPE)


@functools.lru_cache(maxsize=None)
def _empty_union_children(union_type: pa.DataType) -> tuple:
    """An empty array for each member of a tensor buffer union (built once)."""
    return tuple(pa.array([], type=union_type.field(i).type) for i in range(union_type.num_fields))


_TENSOR_MEMBERS = {np.dtype(np.float16): "F16", np.dtype(np.float32): "F32", np.dtype(np.uint8): "U8"}


def _vector_rows(rows: np.ndarray, dtype=np.float32) -> pa.Array:
    """One tensor (a vector of `dtype`) per row of a (n, k) array, as BarChart values.

    Building the Arrow struct directly is ~100x faster than converting n numpy arrays.
    """
    n, k = rows.shape
    member_name = _TENSOR_MEMBERS[np.dtype(dtype)]
    tensor_type = rr.components.TensorDataBatch._ARROW_DATATYPE
    shape_type, names_type, union_type = (tensor_type.field(i).type for i in range(3))
    shape = pa.ListArray.from_arrays(_offsets(np.ones(n, dtype=np.int64)),
                                     pa.array(np.full(n, k, dtype=np.uint64)), type=shape_type)
    children, code = list(_empty_union_children(union_type)), None
    for i in range(union_type.num_fields):
        member = union_type.field(i)
        if member.name == member_name:
            code = union_type.type_codes[i]
            values = pa.array(np.ascontiguousarray(rows, dtype=dtype).reshape(-1))
            children[i] = pa.ListArray.from_arrays(_offsets(np.full(n, k)), values, type=member.type)
    type_ids = pa.py_buffer(np.full(n, code, dtype=np.int8))
    value_offsets = pa.py_buffer(np.arange(n, dtype=np.int32))
    buffer = pa.Array.from_buffers(union_type, n, [None, type_ids, value_offsets], children=children)
    return pa.StructArray.from_arrays([shape, pa.nulls(n, type=names_type), buffer],
                                      fields=[tensor_type.field(i) for i in range(3)])


def _strip_rows(points_xyz: np.ndarray, lengths: np.ndarray) -> pa.Array:
    """One line strip per row: row i holds the next lengths[i] points of `points_xyz`."""
    strip_type = rr.components.LineStrip3DBatch._ARROW_DATATYPE
    points = pa.FixedSizeListArray.from_arrays(
        pa.array(np.ascontiguousarray(points_xyz, dtype=np.float32).reshape(-1)),
        type=strip_type.value_type)
    return pa.ListArray.from_arrays(_offsets(lengths), points, type=strip_type)


def _local_index(lengths: np.ndarray) -> np.ndarray:
    """0, 1, ..., lengths[0]-1, 0, 1, ..., lengths[1]-1, ... (runs of the given lengths)."""
    return np.arange(lengths.sum()) - np.repeat(np.cumsum(lengths) - lengths, lengths)


def _thinned_prefixes(lengths: np.ndarray, keep: int, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Point indices of paths [0:L] for each L in `lengths`, concatenated, and their sizes.

    Each path keeps its last `keep` points and every `stride`-th point before them, so a row
    grows by about 1/stride point per step instead of one (rows hold whole paths).
    """
    full = np.minimum(lengths, keep)                  # recent points, all kept
    thin = -(-(lengths - full) // stride)             # older points 0, stride, 2 stride, ...
    sizes = thin + full
    starts = np.cumsum(sizes) - sizes
    index = np.empty(sizes.sum(), dtype=np.int64)
    index[np.repeat(starts, thin) + _local_index(thin)] = stride * _local_index(thin)
    index[np.repeat(starts + thin, full) + _local_index(full)] = (
        np.repeat(lengths - full, full) + _local_index(full))
    return index, sizes


def _with_z(xy: np.ndarray, z_m: float) -> np.ndarray:
    """(n, 2) points [m] -> (n, 3) float32 points at height z_m."""
    xyz = np.empty((len(xy), 3), dtype=np.float32)
    xyz[:, :2] = xy
    xyz[:, 2] = z_m
    return xyz


# --- buffered per-root state --------------------------------------------------------------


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
    poses: list = field(default_factory=list)
    ranges: list = field(default_factory=list)
    scans: list = field(default_factory=list)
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


# --- the recorder -------------------------------------------------------------------------

BLUEPRINT_NAMES = ("default", "side_by_side", "fig5", "fig6", "fig7")


class Recorder:
    """One Rerun recording of a run: a `.rrd` file, or memory for a notebook.

    path: the `.rrd` file to write (checked before anything starts; an existing file of that
        name is replaced). None keeps the data in memory until `show_in_notebook(recorder)`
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
        self.properties = _property_values(properties or {})
        self.flush_every = int(flush_every)
        self._blueprint = blueprint
        self._roots: dict[str, _RootState] = {}
        self._extents: dict[str, MapExtent] = {}
        self._lidar: tuple[np.ndarray, float] | None = None
        self._closed = False

        self._stream = rr.RecordingStream(application_id, recording_id=recording_id)
        self._stream.set_log_time_enabled(False)  # time comes from our timelines only
        if self.path is not None:
            self._stream.save(self.path)
        self._stream.send_recording_name(_recording_name(self.properties))
        self._stream.send_property(PROPERTY_NAME, rr.AnyValues(**self.properties))
        self._send_blueprint()

    # -- public logging API --

    def log_map(self, occ_map, root: str = "") -> None:
        """Log the occupancy grid (static) at `world/map`, placed in world metres, y up.

        Cell (row 0, col 0) is the top-left; the grid's lower-left corner is at
        `occ_map.origin_m`, each cell `occ_map.resolution_m` wide. Also sets up the static
        look of the explored layer, which uses the same grid.
        """
        root = _clean_root(root)
        extent = MapExtent.of(occ_map)
        layout_changed = root not in self._roots or self._extents.get(root) != extent
        self._extents[root] = extent
        root = self._use(root, send_blueprint=False)
        rows, cols = occ_map.shape
        self._roots[root].map_cells = rows * cols
        cells = np.where(np.asarray(occ_map.occupied, dtype=bool), MAP_OCCUPIED_VALUE, 0).astype(np.uint8)
        corner = [extent.x_m, extent.y_m]
        log = self._stream.log
        log(_entity(root, "world"), rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        # GridMap draws image row 0 at the top (largest y), as OccupancyMap stores it.
        log(_entity(root, "world/map"), rr.GridMap(
            data=cells.tobytes(), format=_grid_format(rows, cols), cell_size=occ_map.resolution_m,
            translation=[*corner, 0.0], colormap=rr.components.Colormap.RvizMap, draw_order=0.0),
            static=True)
        log(_entity(root, "world/explored"), rr.GridMap.from_fields(
            format=_grid_format(rows, cols), cell_size=occ_map.resolution_m,
            translation=[*corner, EXPLORED_Z_M], colormap=rr.components.Colormap.RvizCostmap,
            opacity=EXPLORED_OPACITY, draw_order=1.0), static=True)
        if layout_changed:
            self._send_blueprint()

    def set_lidar(self, beam_angles_rad, max_range_m: float) -> None:
        """Tell the recorder the LiDAR's beam angles [rad, robot frame] and range [m].

        Then `log_step(scan_xy=None, ...)` works: the hits are computed from the ranges and
        poses of a whole batch at once (~1 us a step instead of ~12 us for env.scan_points()).
        For ExploreEnv: `set_lidar(env.world.beam_angles, env.config.max_range_m)`.
        """
        self._lidar = (np.asarray(beam_angles_rad, dtype=np.float64).copy(), float(max_range_m))

    def log_step(self, *, episode: int, step: int, pose, ranges, scan_xy, explored,
                 reward_extrinsic: float, reward_intrinsic: float, root: str = "") -> None:
        """Buffer one step: pose (x [m], y [m], heading [rad]), the 200 ranges in [0, 1], the
        scan hits (n, 2) in world metres (or None: computed from the ranges, see `set_lidar`),
        the explored bool grid (same shape as the map) and the step's rewards. A new `episode`
        (or a step number going back) starts a new path.

        The arrays are copied, so the caller may reuse or mutate them (the env's explored grid
        is updated in place). Call `log_map` for the root first: it places the explored layer.
        Data is sent in batches; see the module docstring.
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
        if scan_xy is None:
            if self._lidar is None:
                raise ValueError("log_step got scan_xy=None; pass the hits (env.scan_points()) "
                                 "or call set_lidar(beam_angles_rad, max_range_m) first.")
            state.scans.append(None)  # computed from the ranges when the batch is sent
        else:
            state.scans.append(np.array(scan_xy, dtype=np.float32).reshape(-1, 2))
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
        `total_step` also for episodes whose steps were not logged.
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
            path = _entity(root, f"curves/{key}")
            if key not in state.curve_styles:
                state.curve_styles.add(key)
                self._stream.log(path, rr.SeriesLines(colors=_curve_color(root, key), widths=2.0,
                                                      names=_series_name(root, key)), static=True)
            self._stream.log(path, rr.Scalars(value))
        self._stream.reset_time()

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
        if self.path is not None:
            self._stream.disconnect()  # writes the file's footer
        self._closed = True

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def roots(self) -> tuple[str, ...]:
        """Roots used so far, in the order they appeared."""
        return tuple(self._roots)

    @property
    def stream(self) -> rr.RecordingStream:
        """The underlying `rr.RecordingStream`, for logging extra entities yourself."""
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

    def _use(self, root: str, send_blueprint: bool = True) -> str:
        """Validate `root` and register it; a new root re-sends a named blueprint."""
        self._check_open()
        root = _clean_root(root)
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
        """Colours, sizes and the robot's body: logged once, static, so steps stay small."""
        color = _root_color(root)
        log = self._stream.log
        log(_entity(root, "world/robot"), rr.Cylinders3D(
            lengths=[0.1], radii=[ROBOT_RADIUS_M], centers=[[0.0, 0.0, 0.05]], colors=[color],
            fill_mode="solid"), static=True)
        log(_entity(root, "world/robot"), rr.Arrows3D(
            origins=[[0.0, 0.0, 0.11]], vectors=[[ROBOT_RADIUS_M * 1.8, 0.0, 0.0]],
            colors=[(20, 20, 20)], radii=0.03), static=True)
        log(_entity(root, "world/scan"), rr.Points3D.from_fields(colors=[(220, 30, 30)], radii=0.04),
            static=True)
        log(_entity(root, "world/trajectory"), rr.LineStrips3D.from_fields(colors=[color], radii=0.03),
            static=True)
        # BarChart.from_fields(color=...) fails without values in 0.41: log the component alone.
        log(_entity(root, "scan/ranges"),
            [rr.components.ColorBatch([color]).described(rr.BarChart.descriptor_color())], static=True)
        for kind in ("extrinsic", "intrinsic"):
            # MinMax: zoomed out, a -100 stays -100 instead of being averaged with its neighbours.
            log(_entity(root, f"rewards/{kind}"), rr.SeriesLines(
                colors=_curve_color(root, f"reward_{kind}"), names=_series_name(root, f"reward {kind}"),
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
        times = _time_columns(state.episode, steps, total_steps)
        send = self._stream.send_columns
        send(_entity(root, "world/robot"), times, _robot_columns(np.asarray(state.poses)))
        hits, counts = _scan_hits(state.scans, state.poses, state.ranges, self._lidar)
        send(_entity(root, "world/scan"), times, _scan_columns(hits, counts))
        send(_entity(root, "world/trajectory"), times, _trajectory_columns(state.trajectory, n))
        send(_entity(root, "scan/ranges"), times, _ranges_columns(state.ranges))
        send(_entity(root, "rewards/extrinsic"), times, rr.Scalars.columns(scalars=np.asarray(state.reward_ext)))
        send(_entity(root, "rewards/intrinsic"), times, rr.Scalars.columns(scalars=np.asarray(state.reward_int)))
        if state.explored:
            rows = np.asarray(state.explored_rows)
            send(_entity(root, "world/explored"),
                 _time_columns(state.episode, steps[rows], total_steps[rows]),
                 _explored_columns(state.explored))
        state.clear_pending()


def _robot_columns(poses: np.ndarray):
    """Transform3D per row from (n, 3) poses (x [m], y [m], heading [rad]): a turn about z."""
    n = len(poses)
    translations = np.zeros((n, 3), dtype=np.float32)
    translations[:, :2] = poses[:, :2]
    quaternions = np.zeros((n, 4), dtype=np.float32)  # (x, y, z, w)
    quaternions[:, 2] = np.sin(poses[:, 2] / 2)
    quaternions[:, 3] = np.cos(poses[:, 2] / 2)
    return rr.Transform3D.columns(translation=translations, quaternion=quaternions)


def _scan_hits(scans: list, poses: list, ranges: list, lidar) -> tuple[np.ndarray, np.ndarray]:
    """All hits of a batch as one (N, 2) array [m] and the number of hits of each row.

    Rows given as None are computed from their pose and ranges: a beam hits when its range
    is below 1 (the maximum), at pose + range * max_range_m towards heading + beam angle, as
    ExploreEnv.scan_points() does.
    """
    computed = {}
    missing = [i for i, scan in enumerate(scans) if scan is None]
    if missing:
        beam_angles, max_range_m = lidar
        pose = np.asarray([poses[i] for i in missing], dtype=np.float64)
        rng = np.stack([ranges[i] for i in missing])
        # cos(heading + beam) from the sum formula: two trig calls per row, not 2 per beam.
        ch, sh = np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3])
        cb, sb = np.cos(beam_angles), np.sin(beam_angles)
        dist = rng * max_range_m
        xy = np.empty(rng.shape + (2,), dtype=np.float32)
        xy[..., 0] = pose[:, 0:1] + dist * (ch * cb - sh * sb)
        xy[..., 1] = pose[:, 1:2] + dist * (sh * cb + ch * sb)
        hit = rng < 1.0
        if len(missing) == len(scans):  # the usual case: one vectorised pass
            return xy[hit], hit.sum(axis=1)
        computed = {i: xy[row][hit[row]] for row, i in enumerate(missing)}
    scans = [computed.get(i, scan) for i, scan in enumerate(scans)]
    counts = np.fromiter((len(scan) for scan in scans), dtype=np.int64, count=len(scans))
    hits = np.concatenate(scans) if counts.sum() else np.zeros((0, 2), np.float32)
    return hits, counts


def _scan_columns(hits: np.ndarray, counts: np.ndarray):
    """Points3D per row: `counts[i]` points of `hits` (N, 2) [m] each, drawn at SCAN_Z_M."""
    return rr.Points3D.columns(positions=_with_z(hits, SCAN_Z_M)).partition(counts)


def _trajectory_columns(trajectory: list, n: int):
    """LineStrips3D for the last n steps: row i holds the episode's path up to its step.

    Points older than TRAJECTORY_KEEP steps are thinned to every TRAJECTORY_STRIDE-th (a
    forward step is ~5 cm, so the path looks the same), which keeps the rows, and with them
    the file and the logging time, 3-4 times smaller.
    """
    path = _with_z(np.asarray(trajectory, dtype=np.float32), TRAJECTORY_Z_M)
    first = len(trajectory) - n + 1
    index, sizes = _thinned_prefixes(np.arange(first, first + n), TRAJECTORY_KEEP, TRAJECTORY_STRIDE)
    return rr.LineStrips3D.columns(strips=_strip_rows(path[index], sizes))


def _ranges_columns(ranges: list):
    """BarChart per row: the ranges in [0, 1], stored as float16 (3 digits; half the bytes)."""
    return rr.BarChart.columns(values=_vector_rows(np.stack(ranges), np.float16))


def _explored_columns(grids: list):
    """GridMap image data per row from grids as bytes (1 seen, 0 not): EXPLORED_VALUE or 0."""
    cells = np.frombuffer(b"".join(grids), dtype=np.uint8).reshape(len(grids), -1)
    return rr.GridMap.columns(data=_blob_rows(cells * np.uint8(EXPLORED_VALUE)))


def _time_columns(episode: int, steps: np.ndarray, total_steps: np.ndarray) -> list:
    """The three timelines for a batch of rows of one episode."""
    return [
        rr.TimeColumn("episode", sequence=np.full(len(steps), episode, dtype=np.int64)),
        rr.TimeColumn("step", sequence=steps),
        rr.TimeColumn("total_step", sequence=total_steps),
    ]


def _finite(value) -> float | None:
    """`value` as a float if it is a finite real number, else None."""
    if isinstance(value, bool) or value is None:
        return None
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _series_name(root: str, key: str) -> str:
    return f"{root}: {key}" if root else key


def _curve_color(root: str, key: str) -> tuple[int, int, int]:
    """Root colour; intrinsic and forward-model series of the same root a lighter tint."""
    color = _root_color(root)
    return _tint(color) if ("intrinsic" in key or "forward" in key) else color


def _property_values(properties: dict) -> dict:
    """Properties as Rerun can store them: numbers, bools and text; dicts and lists as JSON.

    `kit_version` (explore_kit.__version__) and `rerun_version` are added when absent.
    """
    from . import __version__

    values = {"kit_version": __version__, "rerun_version": rr.__version__}
    for key, value in properties.items():
        if not isinstance(key, str) or not key.isidentifier():
            raise ValueError(f"Recording property names must be identifiers, got {key!r}.")
        if isinstance(value, (bool, int, float, str)):
            values[key] = value
        elif isinstance(value, (np.integer, np.floating)):
            values[key] = value.item()
        elif value is None:
            values[key] = "null"
        else:
            values[key] = json.dumps(value, sort_keys=True, default=str)
    return values


def _recording_name(properties: dict) -> str:
    """A short title for the viewer, e.g. "explore_kit map2 reward=curiosity seed=0"."""
    parts = ["explore_kit"]
    parts += [str(properties[k]) for k in ("map",) if k in properties]
    parts += [f"{k}={properties[k]}" for k in ("reward", "policy", "seed") if k in properties]
    return " ".join(parts)


# --- blueprints ---------------------------------------------------------------------------

CURVE_GROUPS = (
    ("Episode steps", ("steps",)),
    ("Returns", ("return_extrinsic", "return_intrinsic")),
    ("Mean intrinsic reward", ("mean_intrinsic",)),
    ("Explored area [m²]", ("coverage_m2",)),
    ("Explored fraction", ("coverage",)),
    ("Epsilon", ("epsilon",)),
    ("Losses", ("loss_q", "loss_forward")),
)


# Camera fitting. Rerun 0.41 has no "fit to bounds" for a blueprint's 3D eye and no way to set
# its field of view: EyeControls3D takes position, look_target, eye_up, kind, speed, tracking
# and spin only, and the viewer draws every 3D eye with a 55 degree vertical field of view
# (re_view_spatial's Eye::DEFAULT_FOV_Y). So the camera height is computed here from the map's
# extent and the aspect ratio (width / height) its view will have in the notebook viewer.
VIEW_FOV_Y_RAD = math.radians(55.0)
"""Vertical field of view of Rerun's 3D view camera (fixed by the viewer) [rad]."""
FIT_MARGIN = 1.25
"""The fitted map spans 1 / FIT_MARGIN (80 %) of the view along its tighter direction."""
NOTEBOOK_VIEWER_PX = (640, 480)
"""Default size of `rerun.notebook.Viewer` (width, height) [px]; blueprints are laid out for it."""
_VIEWER_CHROME_PX = 70   # top bar (~38 px) and the folded time panel (~30 px) [px]
_VIEW_TITLE_PX = 25      # title bar of each view [px]


def camera_height_m(extent: MapExtent, aspect: float = 1.0, margin: float = FIT_MARGIN) -> float:
    """Height above the map [m] at which a camera looking straight down shows all of it.

    `aspect` is the view's width / height. Seen from height h, the view spans
    2 h tan(fov_y / 2) vertically and `aspect` times that horizontally; both must hold the
    map's extent times `margin`. A view wider than `aspect` still shows the whole map.
    """
    if aspect <= 0 or margin <= 0:
        raise ValueError(f"aspect and margin must be positive, got {aspect!r} and {margin!r}.")
    needed_m = margin * max(extent.height_m, extent.width_m / aspect)
    return needed_m / (2.0 * math.tan(VIEW_FOV_Y_RAD / 2.0))


def _view_aspect(width_share: float, height_share: float, viewer_px=None) -> float:
    """Width / height of a view taking these shares of a notebook viewer of `viewer_px`.

    `viewer_px` (width, height) [px] defaults to NOTEBOOK_VIEWER_PX; "auto" or None entries
    fall back to it too (an "auto" width is at least as wide in a usual notebook).
    """
    default_w, default_h = NOTEBOOK_VIEWER_PX
    width, height = viewer_px if viewer_px is not None else (None, None)
    width = width if isinstance(width, (int, float)) and width > 0 else default_w
    height = height if isinstance(height, (int, float)) and height > 0 else default_h
    view_w = width * width_share
    view_h = max((height - _VIEWER_CHROME_PX) * height_share - _VIEW_TITLE_PX, 40.0)
    return view_w / view_h


def map_view(root: str = "", extent: MapExtent | None = None, name: str | None = None,
             aspect: float = 1.0):
    """Top-down 3D view of one root's world: map, explored cells, path, scan and robot.

    With `extent` the camera starts above the map centre, looking down with y up, high enough
    to show the whole map with a margin in a view of width / height `aspect` or wider (see
    `camera_height_m`).
    """
    root = _clean_root(root)
    eye = None
    if extent is not None:
        cx, cy = extent.center_m
        height_m = camera_height_m(extent, aspect)
        eye = rrb.EyeControls3D(position=(cx, cy, height_m), look_target=(cx, cy, 0.0),
                                eye_up=(0.0, 1.0, 0.0), kind=rrb.Eye3DKind.Orbital)
    return rrb.Spatial3DView(origin=_entity(root, "world"), name=name or f"{root or 'world'} map",
                             eye_controls=eye, line_grid=rrb.LineGrid3D(visible=True, spacing=1.0))


def ranges_view(root: str = ""):
    """The 200 LiDAR ranges of the current step as the network sees them (in [0, 1])."""
    root = _clean_root(root)
    return rrb.BarChartView(origin=_entity(root, "scan/ranges"), name=f"{root or 'LiDAR'} ranges")


def curves_view(title: str, keys, roots) -> rrb.TimeSeriesView:
    """One time-series view of `curves/<key>` for every key and root."""
    contents = [_entity(_clean_root(r), f"curves/{k}") for r in roots for k in keys]
    return rrb.TimeSeriesView(origin="/", contents=contents, name=title)


def rewards_view(roots) -> rrb.TimeSeriesView:
    """Per-step rewards of every root."""
    contents = [_entity(_clean_root(r), f"rewards/{k}") for r in roots for k in ("extrinsic", "intrinsic")]
    return rrb.TimeSeriesView(origin="/", contents=contents, name="Reward per step")


def _panels(timeline: str) -> list:
    """Side panels and the time panel folded (notebook cells are small); time on `timeline`."""
    return [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
            rrb.TimePanel(timeline=timeline, state="collapsed")]


def default_blueprint(roots=("",), extents: dict | None = None, occ_map=None,
                      viewer_px=None) -> rrb.Blueprint:
    """Map view(s) with ranges, per-step rewards and the per-episode curves in tabs.

    `extents` maps root -> MapExtent (the Recorder passes them); `occ_map` places the camera
    for every root at once. The cameras fit the whole map in a notebook viewer of
    `viewer_px` (width, height) [px], by default Rerun's 640 x 480. The time panel starts on
    `total_step`, to replay the run.
    """
    roots = tuple(_clean_root(r) for r in roots) or ("",)
    extents = _extents_for(roots, extents, occ_map)
    aspect = _view_aspect(3 / 5 / len(roots), 1.0, viewer_px)  # maps: 3/5 of the width
    maps = rrb.Horizontal(*[map_view(r, extents.get(r), aspect=aspect) for r in roots])
    side = rrb.Vertical(
        rrb.Horizontal(*[ranges_view(r) for r in roots]),
        rrb.Tabs(rewards_view(roots), *[curves_view(t, k, roots) for t, k in CURVE_GROUPS]),
    )
    return rrb.Blueprint(rrb.Horizontal(maps, side, column_shares=[3, 2]), *_panels("total_step"))


FIGURES = {
    5: ("Fig. 5: intrinsic reward per training episode (Map-1)",
        (("Intrinsic return per episode", ("return_intrinsic",)),
         ("Mean intrinsic reward per step", ("mean_intrinsic",))), ("curiosity",)),
    6: ("Fig. 6: training episode steps (Map-1)",
        (("Training episode steps", ("steps",)),), ("curiosity", "extrinsic")),
    7: ("Fig. 7: test episode steps (Map-2)",
        (("Test episode steps", ("steps",)),), ("curiosity", "extrinsic")),
}
"""Paper figure -> (title, (view title, curve keys) pairs, default roots)."""


def figure_blueprint(fig: int, roots=None) -> rrb.Blueprint:
    """Time-series views of a paper figure against the `episode` timeline.

    5: intrinsic reward over training episodes (root "curiosity");
    6: training episode steps, both reward formulations (roots "curiosity", "extrinsic");
    7: test episode steps, both policies. `roots` overrides the figure's default roots.
    """
    if fig not in FIGURES:
        raise ValueError(f"fig must be one of {sorted(FIGURES)} (paper figures), got {fig!r}.")
    title, groups, default_roots = FIGURES[fig]
    roots = tuple(roots) if roots is not None else default_roots
    views = [curves_view(view_title, keys, roots) for view_title, keys in groups]
    return rrb.Blueprint(rrb.Vertical(*views, name=title), *_panels("episode"))


def side_by_side_blueprint(roots=("curiosity", "extrinsic"), extents: dict | None = None,
                           occ_map=None, viewer_px=None) -> rrb.Blueprint:
    """Both policies on one map, side by side: map and ranges per root, Fig. 7 and explored
    area below. The cameras fit the whole map in a notebook viewer of `viewer_px` (width,
    height) [px], by default 640 x 480. The time panel starts on `episode` (each episode's
    end state)."""
    roots = tuple(_clean_root(r) for r in roots)
    extents = _extents_for(roots, extents, occ_map)
    aspect = _view_aspect(1 / max(len(roots), 1), 3 / 4 * 4 / 5, viewer_px)
    columns = [rrb.Vertical(map_view(r, extents.get(r), aspect=aspect), ranges_view(r),
                            row_shares=[4, 1])
               for r in roots]
    curves = rrb.Horizontal(curves_view("Test episode steps (Fig. 7)", ("steps",), roots),
                            curves_view("Explored area [m²]", ("coverage_m2",), roots))
    return rrb.Blueprint(rrb.Vertical(rrb.Horizontal(*columns), curves, row_shares=[3, 1]),
                         *_panels("episode"))


def named_blueprint(name: str, roots, extents: dict | None = None, viewer_px=None) -> rrb.Blueprint:
    """The blueprint called `name` ("default", "side_by_side", "fig5", "fig6", "fig7").

    `viewer_px` (width, height) [px] of the notebook viewer lets the map cameras fit it.
    """
    if name == "default":
        return default_blueprint(roots, extents, viewer_px=viewer_px)
    if name == "side_by_side":
        named = tuple(r for r in roots if r)
        return side_by_side_blueprint(named if len(named) >= 2 else ("curiosity", "extrinsic"),
                                      extents, viewer_px=viewer_px)
    if name in ("fig5", "fig6", "fig7"):
        named = tuple(r for r in roots if r)
        return figure_blueprint(int(name[3]), named or None)
    raise ValueError(f"blueprint must be one of {', '.join(BLUEPRINT_NAMES)}, got {name!r}.")


def _extents_for(roots, extents: dict | None, occ_map) -> dict:
    """root -> MapExtent from the given dict, or the same map for every root."""
    if occ_map is not None:
        return {r: MapExtent.of(occ_map) for r in roots}
    return dict(extents or {})


# --- reading and showing recordings -------------------------------------------------------


def read_recording(path):
    """The recording of a `.rrd` file as a Rerun store (`rerun.chunk.RrdReader(path).store()`).

    Use `.schema().entity_paths()`, `.schema().index_columns()` and `.stream().to_chunks()`.
    A file still being written (no footer yet) is read whole into a `ChunkStore` instead.
    """
    from rerun.chunk import RrdReader

    path = Path(path).expanduser()
    if not path.is_file():
        raise FileNotFoundError(f"Recording '{path}' does not exist.")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*no footer.*")
        reader = RrdReader(path)
        try:
            return reader.store()
        except RuntimeError:
            return reader.stream().collect()


def entity_paths(path) -> list[str]:
    """Entity paths in a `.rrd` file, e.g. ["/world/map", "/world/scan", ...]."""
    return read_recording(path).schema().entity_paths()


def recording_properties(path) -> dict:
    """The run's facts stored by a Recorder (kit_version, map, seed, config as JSON text, ...)."""
    values = {}
    for chunk in read_recording(path).stream().to_chunks():
        if chunk.entity_path == f"/__properties/{PROPERTY_NAME}":
            for key, cells in chunk.to_record_batch().to_pydict().items():
                if not key.startswith("rerun.controls"):
                    cell = cells[-1]
                    values[key] = cell[0] if isinstance(cell, list) and len(cell) == 1 else cell
    return values


def roots_in(path) -> tuple[str, ...]:
    """Roots of the maps in a recording: ("",) or e.g. ("curiosity", "extrinsic")."""
    roots = []
    for entity in entity_paths(path):
        if entity.endswith("/world/map"):
            roots.append(entity[: -len("/world/map")].strip("/"))
    return tuple(sorted(roots)) or ("",)


def _map_extents_in(store) -> dict:
    """root -> MapExtent, read back from the GridMaps at <root>/world/map."""
    extents = {}
    for chunk in store.stream().to_chunks():
        if not chunk.entity_path.endswith("/world/map"):
            continue
        row = {k: v[-1] for k, v in chunk.to_record_batch().to_pydict().items()}
        try:
            fmt = row["GridMap:format"][0]
            cell = float(row["GridMap:cell_size"][0])
            corner = row.get("GridMap:translation", [[0.0, 0.0, 0.0]])[0]
        except (KeyError, TypeError, IndexError):
            continue
        root = chunk.entity_path[: -len("/world/map")].strip("/")
        extents[root] = MapExtent(float(corner[0]), float(corner[1]),
                                  fmt["width"] * cell, fmt["height"] * cell)
    return extents


_open_viewers: list = []  # keeps file-snapshot streams alive while their viewer is shown


def show_in_notebook(recorder_or_path, blueprint=None, width: int | str | None = None,
                     height: int | str | None = None) -> None:
    """Show a Recorder (live) or a `.rrd` file in a Jupyter cell with Rerun's notebook viewer.

    - A memory Recorder (path=None): everything logged so far, then live updates (in batches).
    - A file Recorder or a path: a snapshot of the file as written so far.
    `blueprint` defaults to the recorder's own, or for a file to `default_blueprint` (or the
    side-by-side one when the file holds several roots). The viewer's code is served from the
    installed package (RERUN_NOTEBOOK_ASSET=serve-local), so no internet is needed. With the
    environment variable EXPLORE_KIT_NO_VIEWER=1 (tests, CI) nothing is shown.
    """
    source = recorder_or_path
    if not isinstance(source, Recorder):
        source = Path(source).expanduser()
        if not source.is_file():
            raise FileNotFoundError(f"Recording '{source}' does not exist.")
    if os.environ.get("EXPLORE_KIT_NO_VIEWER") == "1":
        return None
    _prefer_local_viewer_assets()
    from rerun.notebook import Viewer

    viewer_px = (width, height)  # the map cameras fit a viewer of this size
    if isinstance(source, Recorder) and source.path is None:
        if not source._closed:
            source.flush()
        Viewer(recording=source.stream, width=width, height=height,
               blueprint=blueprint if blueprint is not None else source.blueprint(viewer_px)).display()
        return None
    if isinstance(source, Recorder):
        if not source._closed:
            source.flush()
        if blueprint is None:
            blueprint = source.blueprint(viewer_px)
        source = source.path
    store = read_recording(source)
    if blueprint is None:
        roots = roots_in(source)
        extents = _map_extents_in(store)
        named = tuple(r for r in roots if r)
        blueprint = (side_by_side_blueprint(named, extents, viewer_px=viewer_px) if len(named) >= 2
                     else default_blueprint(roots, extents, viewer_px=viewer_px))
    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*no footer.*")
        entry = RrdReader(source).recordings()[0]
    stream = rr.RecordingStream(entry.application_id, recording_id=entry.recording_id,
                                send_properties=False)
    viewer = Viewer(recording=stream, width=width, height=height, blueprint=blueprint)
    stream.send_chunks(store.stream())
    stream.flush()
    _open_viewers.append(stream)
    viewer.display()
    return None
