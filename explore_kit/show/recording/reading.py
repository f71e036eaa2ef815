"""Reading recordings back: a `.rrd` file as a Rerun store, its entities, roots and properties."""

from __future__ import annotations

import warnings
from pathlib import Path

from rerun.chunk import RrdReader

from explore_kit.show.recording.entities import MapExtent, root_of
from explore_kit.show.recording.properties import properties_in


def read_recording(path):
    """The recording of a `.rrd` file as a Rerun store (`rerun.chunk.RrdReader(path).store()`).

    Use `.schema().entity_paths()`, `.schema().index_columns()` and `.stream().to_chunks()`.
    A file still being written (no footer yet) is read whole into a `ChunkStore` instead.
    """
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


def first_recording_entry(path):
    """The first recording entry of a `.rrd` file (its application_id and recording_id)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*no footer.*")
        return RrdReader(path).recordings()[0]


def entity_paths(path) -> list[str]:
    """Entity paths in a `.rrd` file, e.g. ["/world/map", "/world/robot/scan", ...]."""
    return read_recording(path).schema().entity_paths()


def recording_properties(path) -> dict:
    """The run's facts stored by a Recorder (kit_version, map, seed, config as JSON text, ...)."""
    return properties_in(read_recording(path))


def roots_in(path) -> tuple[str, ...]:
    """Roots of the maps in a recording: ("",) or e.g. ("curiosity", "extrinsic")."""
    roots = [root_of(e, "world/map") for e in entity_paths(path)]
    return tuple(sorted(r for r in roots if r is not None)) or ("",)


def map_extents_in(store) -> dict:
    """root -> MapExtent [m], read back from the GridMaps at <root>/world/map."""
    extents = {}
    for chunk in store.stream().to_chunks():
        root = root_of(chunk.entity_path, "world/map")
        if root is None:
            continue
        row = {k: v[-1] for k, v in chunk.to_record_batch().to_pydict().items()}
        try:
            fmt = row["GridMap:format"][0]
            cell = float(row["GridMap:cell_size"][0])
            corner = row.get("GridMap:translation", [[0.0, 0.0, 0.0]])[0]
        except (KeyError, TypeError, IndexError):
            continue
        extents[root] = MapExtent(float(corner[0]), float(corner[1]),
                                  fmt["width"] * cell, fmt["height"] * cell)
    return extents
