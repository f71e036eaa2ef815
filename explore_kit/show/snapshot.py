"""A still picture (PNG) or a short animation (GIF) of one episode of a Rerun recording.

    explore-kit snapshot results/test_map2.rrd --out docs/robot_exploring.png [--episode 0]

The picture is read from the `.rrd` file alone, through the kit's reading API
(`explore_kit.show.recording.read_recording`, `roots_in`), so it shows what the recording holds:

- the occupancy grid of `<root>/world/map`: walls dark grey, free space white;
- the cells the LiDAR had seen at the end of the episode (`<root>/world/explored`, the last
  grid logged in that episode), tinted in the root's colour;
- the path of the episode, one point per logged step (the translations of `<root>/world/robot`,
  not the thinned `world/trajectory` strips), as a line in the root's colour, the start as a
  hollow circle and the last pose as a filled disc with an arrow along the heading;
- one panel per root (policy), side by side, with a legend naming the root, the steps logged
  and the explored area of the episode (`<root>/curves/coverage_m2`) when the recording has it.

Units: axes in metres in the world frame (x east, y north, as the map is placed in the
recording); headings in radians; areas in m². A `.gif` output draws the same panels at
`frames` moments of the episode (every root at the same step index), with Pillow.

A missing file, a file that is not a Rerun recording, a recording without a map, or an
episode it does not hold is refused with one sentence (`SnapshotError`, a `ValueError`, or a
`FileNotFoundError`); the CLI prints it and exits with code 2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from explore_kit.show.recording.entities import ROBOT_RADIUS_M, MapExtent, root_color, root_of
from explore_kit.show.recording.reading import read_recording

SUFFIXES = (".png", ".gif")
WALL_GREY = (0.33, 0.33, 0.33)
EXPLORED_ALPHA = 0.35


class SnapshotError(ValueError):
    """A recording that cannot be drawn, said in one sentence."""


@dataclass(frozen=True)
class MapGrid:
    """The occupancy grid of one root: `occupied[row, col]`, row 0 at the top (largest y)."""

    occupied: np.ndarray
    extent: MapExtent

    @property
    def cell_m(self) -> float:
        """Width of one cell [m]."""
        return self.extent.width_m / self.occupied.shape[1]


@dataclass(frozen=True)
class EpisodeTrack:
    """One root's episode as logged: steps, poses (x [m], y [m], heading [rad]) and the
    explored grids (bool, the map's shape) with the step index each was logged at."""

    root: str
    episode: int
    steps: np.ndarray          # (n,) step within the episode
    poses: np.ndarray          # (n, 3)
    explored_steps: np.ndarray  # (k,)
    explored: list             # k bool grids
    explored_m2: float | None  # curves/coverage_m2 of the episode, if recorded

    def explored_at(self, step: int) -> np.ndarray | None:
        """The explored grid as it was at `step` (the last one logged at or before it)."""
        index = np.searchsorted(self.explored_steps, step, side="right") - 1
        return self.explored[index] if index >= 0 else None


def _heading(quaternion) -> float:
    """Heading [rad] of a turn about z given as (x, y, z, w)."""
    _, _, z, w = (float(v) for v in quaternion)
    return 2.0 * math.atan2(z, w)


def read_episode(path, episode: int | None = None, roots=None) -> tuple[dict, dict]:
    """(root -> MapGrid, root -> EpisodeTrack) of one episode of a recording.

    episode: the `episode` timeline's value; None takes the first episode with logged steps.
    roots: the roots to read (e.g. ["curiosity"]); None takes every root that has a map.
    """
    path = Path(path).expanduser()
    try:
        store = read_recording(path)
    except FileNotFoundError:
        raise
    except Exception as err:  # Rerun says RuntimeError for a file that is not an .rrd
        raise SnapshotError(f"'{path}' is not a Rerun recording the kit can read ({err}).") from None

    maps, explored_static, poses, explored, area = {}, {}, {}, {}, {}
    for chunk in store.stream().to_chunks():
        name = chunk.entity_path
        batch = chunk.to_record_batch()
        if chunk.is_static:
            root = root_of(name, "world/map")
            if root is not None and "GridMap:data" in batch.schema.names:
                row = batch.slice(batch.num_rows - 1).to_pylist()[0]
                fmt, cell = row["GridMap:format"][0], float(row["GridMap:cell_size"][0])
                corner = (row.get("GridMap:translation") or [[0.0, 0.0, 0.0]])[0]
                cells = np.frombuffer(bytes(row["GridMap:data"][0]), dtype=np.uint8)
                grid = cells.reshape(fmt["height"], fmt["width"]) > 0
                maps[root] = MapGrid(grid, MapExtent(float(corner[0]), float(corner[1]),
                                                     fmt["width"] * cell, fmt["height"] * cell))
            continue
        if "episode" not in batch.schema.names:
            continue
        episodes = np.asarray(batch.column("episode").to_numpy(zero_copy_only=False))
        for sub, store_in in (("world/robot", poses), ("world/explored", explored),
                              ("curves/coverage_m2", area)):
            root = root_of(name, sub)
            if root is not None:
                store_in.setdefault(root, []).append((episodes, batch))

    if not maps:
        raise SnapshotError(f"'{path}' holds no map (no <root>/world/map entity): "
                            "was it written by the kit's Recorder?")
    wanted = sorted(maps) if not roots else [str(r).strip("/") for r in roots]
    unknown = [r for r in wanted if r not in maps]
    if unknown:
        raise SnapshotError(f"'{path}' has no root {unknown[0]!r}; its roots are "
                            f"{', '.join(repr(r) for r in sorted(maps))}.")
    logged = sorted({int(e) for r in wanted for eps, _ in poses.get(r, []) for e in eps})
    if not logged:
        raise SnapshotError(f"'{path}' holds no logged steps of {', '.join(wanted) or 'its root'}.")
    if episode is None:
        episode = logged[0]
    if episode not in logged:
        shown = ", ".join(str(e) for e in logged[:20]) + (", ..." if len(logged) > 20 else "")
        raise SnapshotError(f"'{path}' has no logged steps of episode {episode}; it has "
                            f"episodes {shown}.")

    tracks = {}
    for root in wanted:
        steps, xyh = [], []
        for eps, batch in poses.get(root, []):
            mask = eps == episode
            if not mask.any() or "Transform3D:translation" not in batch.schema.names:
                continue
            part = batch.filter(mask)
            steps += part.column("step").to_pylist()
            quaternions = part.column("Transform3D:quaternion").to_pylist()
            for t, q in zip(part.column("Transform3D:translation").to_pylist(), quaternions):
                xyh.append((t[0][0], t[0][1], _heading(q[0]) if q else 0.0))
        if not steps:
            continue
        order = np.argsort(steps, kind="stable")
        shape = maps[root].occupied.shape
        grid_steps, grids = [], []
        for eps, batch in explored.get(root, []):
            mask = eps == episode
            if not mask.any() or "GridMap:data" not in batch.schema.names:
                continue
            part = batch.filter(mask)
            for step, data in zip(part.column("step").to_pylist(), part.column("GridMap:data")):
                if data.is_valid and len(data) and len(data[0]) == shape[0] * shape[1]:
                    grid_steps.append(step)
                    grids.append(np.asarray(data[0].values).reshape(shape) > 0)
        grid_order = np.argsort(grid_steps, kind="stable")
        m2 = None
        for eps, batch in area.get(root, []):
            mask = eps == episode
            if mask.any() and "Scalars:scalars" in batch.schema.names:
                m2 = float(batch.filter(mask).column("Scalars:scalars").to_pylist()[-1][0])
        tracks[root] = EpisodeTrack(root, int(episode), np.asarray(steps)[order],
                                    np.asarray(xyh, dtype=float).reshape(-1, 3)[order],
                                    np.asarray(grid_steps, dtype=int)[grid_order],
                                    [grids[i] for i in grid_order], m2)
    return {r: maps[r] for r in tracks}, tracks


def _rgb(root: str) -> tuple[float, float, float]:
    return tuple(c / 255 for c in root_color(root))


class _Panel:
    """One root's axes: the map, the explored tint, the path and the robot, updatable per frame."""

    def __init__(self, ax, grid: MapGrid, track: EpisodeTrack, title: str):
        from matplotlib.patches import Circle, Patch

        e = grid.extent
        self.track, self.grid = track, grid
        self.bounds = (e.x_m, e.x_m + e.width_m, e.y_m, e.y_m + e.height_m)
        color = _rgb(track.root)
        walls = np.ones(grid.occupied.shape + (3,))
        walls[grid.occupied] = WALL_GREY
        ax.imshow(walls, extent=self.bounds, origin="upper", interpolation="nearest", zorder=0)
        self.tint = np.zeros(grid.occupied.shape + (4,))
        self.tint[..., :3] = color
        self.explored = ax.imshow(self.tint, extent=self.bounds, origin="upper",
                                  interpolation="nearest", zorder=1)
        x0, y0 = track.poses[0, :2]
        ax.plot([x0], [y0], "o", mfc="none", mec=color, mew=1.5, ms=7, zorder=3)
        (self.path,) = ax.plot([], [], "-", color=color, lw=1.6, zorder=2)
        self.robot = Circle((x0, y0), ROBOT_RADIUS_M, color=color, ec="black", lw=0.8, zorder=4)
        ax.add_patch(self.robot)
        self.arrow = None
        self.ax = ax
        area = "" if track.explored_m2 is None else f", {track.explored_m2:.1f} m² explored"
        name = track.root or "policy"
        ax.legend(handles=[
            ax.plot([], [], "-", color=color, lw=1.6)[0],
            Patch(facecolor=(*color, EXPLORED_ALPHA), edgecolor="none"),
            ax.plot([], [], "o", mfc="none", mec=color, mew=1.5)[0],
        ], labels=[f"{name}: path, {len(track.steps) - 1} steps",
                   f"cells seen{area}", "start; disc: last pose"],
            loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8, frameon=False)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_xlim(*self.bounds[:2])
        ax.set_ylim(*self.bounds[2:])
        ax.set_aspect("equal")

    def show(self, upto: int) -> None:
        """Draw the episode as it was at row `upto` of the path (the last row: the end)."""
        upto = min(upto, len(self.track.steps) - 1)
        xy = self.track.poses[: upto + 1, :2]
        self.path.set_data(xy[:, 0], xy[:, 1])
        grid = self.track.explored_at(int(self.track.steps[upto]))
        self.tint[..., 3] = 0.0 if grid is None else np.where(grid, EXPLORED_ALPHA, 0.0)
        self.explored.set_data(self.tint)
        x, y, heading = self.track.poses[upto]
        self.robot.center = (x, y)
        if self.arrow is not None:
            self.arrow.remove()
        length = 2.2 * ROBOT_RADIUS_M
        self.arrow = self.ax.annotate(
            "", xy=(x + length * math.cos(heading), y + length * math.sin(heading)), xytext=(x, y),
            arrowprops=dict(arrowstyle="-|>", color="black", lw=1.2), zorder=5)
        self.arrow.set_in_layout(False)


def snapshot(path, out, *, episode: int | None = None, roots=None, frames: int = 40,
             dpi: int = 110, title: str | None = None) -> Path:
    """Draw one episode of the recording `path` to `out` (.png: the end of the episode;
    .gif: `frames` moments of it, 8 per second, the last held). Returns `out`.

    episode: the `episode` timeline's value (None: the first logged). roots: which roots, one
    panel each (None: all with a map). Axes in metres; see the module docstring.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    out = Path(out).expanduser()
    if out.suffix.lower() not in SUFFIXES:
        raise SnapshotError(f"--out must end in .png or .gif, got '{out}'.")
    if frames < 2:
        raise SnapshotError(f"frames must be at least 2, got {frames}.")
    if not out.parent.is_dir():
        raise SnapshotError(f"The folder of --out '{out.parent}' does not exist.")
    grids, tracks = read_episode(path, episode, roots)
    from explore_kit.show.recording.reading import recording_properties

    try:
        map_name = recording_properties(path).get("map")
    except Exception:  # properties are a courtesy: a recording without them still draws
        map_name = None
    n = len(tracks)
    fig, axes = plt.subplots(1, n, figsize=(5.6 * n, 5.0), squeeze=False, constrained_layout=True)
    first = next(iter(tracks.values()))
    where = f"{map_name}, " if map_name else ""
    fig.suptitle(title or f"{Path(path).name}: {where}episode {first.episode}", fontsize=11)
    panels = [_Panel(ax, grids[root], track, f"{track.root or 'policy'}")
              for ax, (root, track) in zip(axes[0], tracks.items())]
    longest = max(len(p.track.steps) for p in panels)
    if out.suffix.lower() == ".png":
        for panel in panels:
            panel.show(longest)
        fig.savefig(out, dpi=dpi)
        plt.close(fig)
        return out

    from PIL import Image

    for panel in panels:
        panel.show(longest)
    fig.canvas.draw()  # lay the figure out once, at the end, then keep that layout
    fig.set_layout_engine("none")
    images = []
    for upto in np.unique(np.linspace(0, longest - 1, frames).round().astype(int)):
        for panel in panels:
            panel.show(int(upto))
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=64))
    plt.close(fig)
    durations = [125] * (len(images) - 1) + [2000]
    images[0].save(out, save_all=True, append_images=images[1:], duration=durations, loop=0)
    return out
