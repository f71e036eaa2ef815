"""The entity tree of a recording: paths, timelines, drawing constants and colours.

Every entity lives under an optional root, so two policies fit side by side in one recording
("curiosity/world/map", "extrinsic/world/map"); with root "" the paths are as below.

| entity                                   | archetype                                   | logged        |
|------------------------------------------|---------------------------------------------|---------------|
| `world`                                  | ViewCoordinates RIGHT_HAND_Z_UP (static)    | `log_map`     |
| `world/map`                              | GridMap (static)                            | `log_map`     |
| `world/explored`                         | GridMap, only when the cells change         | `log_step`    |
| `world/robot`                            | Transform3D (x, y, turn about z) + static body and arrow | `log_step` |
| `world/robot/scan`                       | Points3D in the robot frame (z = 5 cm)      | `log_step`    |
| `world/trajectory`                       | LineStrips3D, path of this episode [m]      | `log_step`    |
| `scan/ranges`                            | BarChart, 200 ranges in [0, 1]              | `log_step`    |
| `rewards/extrinsic`, `rewards/intrinsic` | Scalars, reward of each step                | `log_step`    |
| `curves/<key>`                           | Scalars, one value per episode              | `log_episode` |

The scan is a child of the robot, as in Rerun's robot examples: its points are the beams' hits
in the robot frame (range [m] times (cos, sin) of the beam angle, x forward, y left), and the
robot's Transform3D places them in the world.

Why 3D archetypes in a 2D task: Rerun's GridMap is drawn as a plane in a 3D scene, and a 2D
view draws y downwards and shows no GridMap. So the map view is a Spatial3DView looking
straight down, and the scan, path and robot sit at small heights above the map (z in metres).

Timelines (all sequences):
- `episode`: the episode index. Scrub it to see the end of each episode; curves live here.
- `step`: the step within its episode (0 is the reset). Handy for queries ("step 50 of every
  episode"); scrubbing it mixes episodes.
- `total_step`: rows since the start of the run of this root. An episode of N steps has N + 1
  rows (the reset, then steps 1..N), so the next episode starts N + 1 higher and total_step is
  strictly increasing. Episodes whose steps were not logged (training's `record_every`) still
  advance it, by the `steps` of their `log_episode` row. Curves carry it too, at the last step
  of their episode.
"""

from __future__ import annotations

from dataclasses import dataclass

TIMELINES = ("episode", "step", "total_step")

CURVE_KEYS = ("steps", "return_extrinsic", "return_intrinsic", "mean_intrinsic", "coverage",
              "coverage_m2", "epsilon", "loss_q", "loss_forward")
"""Keys of a per-episode CSV row that `log_episode` turns into `curves/<key>`."""

# Heights keep the layers apart in the 3D view [m].
EXPLORED_Z_M = 0.01
TRAJECTORY_Z_M = 0.03
SCAN_Z_M = 0.05
ROBOT_RADIUS_M = 0.2          # drawing size only [m]
TRAJECTORY_KEEP = 8           # last steps of a path kept point by point
TRAJECTORY_STRIDE = 4         # older path points: every 4th
MAP_OCCUPIED_VALUE = 100      # RViz map colormap: 0 white (free), 100 black (wall)
EXPLORED_VALUE = 12           # RViz costmap colormap: 0 transparent, 12 blue
EXPLORED_OPACITY = 0.45
SCAN_COLOR = (220, 30, 30)

ROOT_COLORS = {"": (31, 119, 180), "curiosity": (31, 119, 180), "extrinsic": (255, 127, 14)}
"""Series colours per root, as in the paper: blue for curiosity, orange for extrinsic only."""
_OTHER_COLORS = ((44, 160, 44), (214, 39, 40), (148, 103, 189), (140, 86, 75))


def clean_root(root: str) -> str:
    """A root such as "curiosity" without surrounding slashes ("" for none)."""
    if not isinstance(root, str):
        raise TypeError(f"root must be a string such as 'curiosity', got {root!r}.")
    return root.strip("/")


def entity(root: str, sub: str) -> str:
    """Entity path of `sub` (e.g. "world/map") under `root`."""
    return f"/{root}/{sub}" if root else f"/{sub}"


def root_of(entity_path: str, sub: str) -> str | None:
    """The root of `entity_path` if it ends in `sub` ("/curiosity/world/map" -> "curiosity")."""
    suffix = f"/{sub}"
    return entity_path[: -len(suffix)].strip("/") if entity_path.endswith(suffix) else None


def root_color(root: str) -> tuple[int, int, int]:
    """A stable colour for a root: the paper's blue/orange, else one from a small palette."""
    if root in ROOT_COLORS:
        return ROOT_COLORS[root]
    return _OTHER_COLORS[sum(root.encode()) % len(_OTHER_COLORS)]


def curve_color(root: str, key: str) -> tuple[int, int, int]:
    """Root colour; intrinsic and forward-model series of the same root 45 % towards white."""
    color = root_color(root)
    if "intrinsic" in key or "forward" in key:
        return tuple(int(c + (255 - c) * 0.45) for c in color)
    return color


def series_name(root: str, key: str) -> str:
    """Legend name of a series, e.g. "curiosity: steps"."""
    return f"{root}: {key}" if root else key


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
        """Centre (x, y) of the map [m]."""
        return self.x_m + self.width_m / 2, self.y_m + self.height_m / 2
