"""Rerun recordings of exploration runs: one entity tree, three timelines, blueprints, `.rrd` files.

A `Recorder` writes one recording per run (a `.rrd` file, or memory for a notebook);
`show_in_notebook` embeds Rerun's viewer; `read_recording` and friends read a file back.

| module       | what                                                                  |
|--------------|-----------------------------------------------------------------------|
| `entities`   | the entity tree and timelines, drawing constants, colours, MapExtent  |
| `properties` | the run's facts stored in the recording                               |
| `recorder`   | `Recorder`: buffers steps, sends them per batch                       |
| `columns`    | buffered steps as `rr.send_columns` columns (public Rerun API only)   |
| `blueprints` | viewer layouts: map views, curves, paper figures 5-7                  |
| `reading`    | `.rrd` files read back: store, entities, roots, properties            |
| `notebook`   | `show_in_notebook`                                                    |

The entity tree (root "" shown; see entities.py): `world/map`, `world/explored`,
`world/robot` (Transform3D from the pose) with its child `world/robot/scan` (hits in the robot
frame), `world/trajectory`, `scan/ranges`, `rewards/*`, `curves/<key>`.
"""

from explore_kit.show.recording.blueprints import (BLUEPRINT_NAMES, CURVE_GROUPS, FIGURES, FIT_MARGIN, NOTEBOOK_VIEWER_PX,
                         VIEW_FOV_Y_RAD, camera_height_m, curves_view, default_blueprint,
                         figure_blueprint, map_view, named_blueprint, ranges_view, rewards_view,
                         side_by_side_blueprint)
from explore_kit.show.recording.entities import (CURVE_KEYS, EXPLORED_OPACITY, EXPLORED_VALUE, EXPLORED_Z_M,
                       MAP_OCCUPIED_VALUE, ROBOT_RADIUS_M, ROOT_COLORS, SCAN_Z_M, TIMELINES,
                       TRAJECTORY_KEEP, TRAJECTORY_STRIDE, TRAJECTORY_Z_M, MapExtent)
from explore_kit.show.recording.notebook import prefer_local_viewer_assets, show_in_notebook
from explore_kit.show.recording.properties import PROPERTY_NAME
from explore_kit.show.recording.reading import entity_paths, read_recording, recording_properties, roots_in
from explore_kit.show.recording.recorder import Recorder, check_recording_path

prefer_local_viewer_assets()  # before anything imports rerun_notebook

__all__ = [
    "CURVE_KEYS", "Recorder", "check_recording_path", "default_blueprint", "figure_blueprint",
    "side_by_side_blueprint", "named_blueprint", "show_in_notebook", "read_recording",
    "recording_properties", "entity_paths", "roots_in", "camera_height_m",
]
