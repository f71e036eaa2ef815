"""The learned explorer's training curves in Rerun, live or from its logs.

    curves = TrainingCurves("runs/explorer_curves.rrd")   # or TrainingCurves() in memory
    curves.show()                                         # the notebook viewer, live
    ExplorerTrainer(config, folder).run(on_rollout=curves.log)
    curves.close()

Entities: `explorer/train/<column>` (a point a rollout: explored_m2 of the episodes that ended in
it [m²], collision_rate, entropy [nats], policy_loss, value_loss, approx_kl) and
`explorer/validation/explored_m2` [m²] (greedy, from the validation maps' starts), all on the
`env_steps` timeline. `from_logs(folder)` replays a run's train.csv and validation.csv.
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import rerun as rr

from explore_kit.show.recording.notebook import prefer_local_viewer_assets
from explore_kit.show.recording.recorder import check_recording_path

TRAIN_CURVES = ("explored_m2", "collision_rate", "entropy", "policy_loss", "value_loss", "approx_kl")


class TrainingCurves:
    """A Rerun stream of training curves: in memory (path None) or in a `.rrd` file."""

    def __init__(self, path=None, application_id: str = "explore_kit_explorer"):
        self.path = check_recording_path(path) if path is not None else None
        self.stream = rr.RecordingStream(application_id)
        self.stream.set_log_time_enabled(False)
        if self.path is not None:
            self.stream.save(self.path)

    def log(self, row: dict) -> None:
        """One train.csv row (a rollout) or validation.csv row (it has "best")."""
        self.stream.set_time("env_steps", sequence=int(float(row["env_steps"])))
        kind, keys = ("validation", ("explored_m2",)) if "best" in row else ("train", TRAIN_CURVES)
        for key in keys:
            value = float(row[key])
            if math.isfinite(value):
                self.stream.log(f"explorer/{kind}/{key}", rr.Scalars(value))

    def show(self, width: int = 800, height: int = 400) -> None:
        """The notebook viewer on this stream (nothing with EXPLORE_KIT_NO_VIEWER=1)."""
        if os.environ.get("EXPLORE_KIT_NO_VIEWER") == "1":
            return
        prefer_local_viewer_assets()
        from rerun.notebook import Viewer

        Viewer(recording=self.stream, width=width, height=height).display()

    def close(self) -> None:
        self.stream.flush()
        if self.path is not None:
            self.stream.disconnect()


def from_logs(folder, path=None) -> TrainingCurves:
    """The curves of a finished (or running) run folder, replayed from its CSV logs."""
    curves = TrainingCurves(path)
    for name in ("train.csv", "validation.csv"):
        file = Path(folder) / name
        if file.is_file():
            with open(file, newline="") as f:
                for row in csv.DictReader(f):
                    curves.log(row)
    return curves
