"""Recording properties: the facts of a run (kit version, map, seed, config) stored in the file."""

from __future__ import annotations

import json

import numpy as np
import rerun as rr

from explore_kit import __version__

PROPERTY_NAME = "explore_kit"
"""Recording property under which the run's facts are stored (entity /__properties/explore_kit)."""


def property_values(properties: dict) -> dict:
    """Properties as Rerun can store them: numbers, bools and text; dicts and lists as JSON.

    `kit_version` (explore_kit.__version__) and `rerun_version` are added when absent.
    """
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


def recording_name(properties: dict) -> str:
    """A short title for the viewer, e.g. "explore_kit map2 reward=curiosity seed=0"."""
    parts = ["explore_kit"]
    parts += [str(properties[k]) for k in ("map",) if k in properties]
    parts += [f"{k}={properties[k]}" for k in ("reward", "policy", "seed") if k in properties]
    return " ".join(parts)


def send_properties(stream: rr.RecordingStream, properties: dict) -> None:
    """Name the recording and store `properties` (from `property_values`) in it."""
    stream.send_recording_name(recording_name(properties))
    stream.send_property(PROPERTY_NAME, rr.AnyValues(**properties))


def properties_in(store) -> dict:
    """The properties a Recorder stored, read back from a Rerun store (see reading.py)."""
    values = {}
    for chunk in store.stream().to_chunks():
        if chunk.entity_path == f"/__properties/{PROPERTY_NAME}":
            for key, cells in chunk.to_record_batch().to_pydict().items():
                if not key.startswith("rerun.controls"):
                    cell = cells[-1]
                    values[key] = cell[0] if isinstance(cell, list) and len(cell) == 1 else cell
    return values
