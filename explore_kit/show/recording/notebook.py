"""The notebook viewer: a Recorder (live) or a `.rrd` file in a Jupyter cell."""

from __future__ import annotations

import os
from pathlib import Path

import rerun as rr

from explore_kit.show.recording.blueprints import default_blueprint, side_by_side_blueprint
from explore_kit.show.recording.reading import first_recording_entry, map_extents_in, read_recording, roots_in
from explore_kit.show.recording.recorder import Recorder


def prefer_local_viewer_assets() -> None:
    """Make the notebook viewer load its code from the installed package (works offline).

    `rerun_notebook` reads RERUN_NOTEBOOK_ASSET once, when it is first imported; without
    "serve-local" it fetches the viewer from the internet. Called before any import of it.
    """
    os.environ.setdefault("RERUN_NOTEBOOK_ASSET", "serve-local")


_open_viewers: list = []  # keeps file-snapshot streams alive while their viewer is shown


def show_in_notebook(recorder_or_path, blueprint=None, width: int | str | None = None,
                     height: int | str | None = None) -> None:
    """Show a Recorder (live) or a `.rrd` file in a Jupyter cell with Rerun's notebook viewer.

    - A memory Recorder (path=None): everything logged so far, then live updates (in batches).
    - A file Recorder or a path: a snapshot of the file as written so far.
    `blueprint` defaults to the recorder's own, or for a file to `default_blueprint` (or the
    side-by-side one when the file holds several roots). `width` and `height` [px] size the
    viewer, and the map cameras fit it. The viewer's code is served from the installed package
    (RERUN_NOTEBOOK_ASSET=serve-local), so no internet is needed. With the environment
    variable EXPLORE_KIT_NO_VIEWER=1 (tests, CI) nothing is shown.
    """
    source = recorder_or_path
    if not isinstance(source, Recorder):
        source = Path(source).expanduser()
        if not source.is_file():
            raise FileNotFoundError(f"Recording '{source}' does not exist.")
    if os.environ.get("EXPLORE_KIT_NO_VIEWER") == "1":
        return None
    prefer_local_viewer_assets()
    # Imported here, after the line above: the viewer reads where its assets are when it loads
    # (and rerun_notebook is heavy and needed only in a notebook).
    from rerun.notebook import Viewer

    viewer_px = (width, height)
    if isinstance(source, Recorder):
        if not source.closed:
            source.flush()
        if blueprint is None:
            blueprint = source.blueprint(viewer_px)
        if source.path is None:  # memory: the viewer follows the recorder's stream, live
            Viewer(recording=source.stream, width=width, height=height, blueprint=blueprint).display()
            return None
        source = source.path
    store = read_recording(source)
    if blueprint is None:
        roots = roots_in(source)
        extents = map_extents_in(store)
        named = tuple(r for r in roots if r)
        blueprint = (side_by_side_blueprint(named, extents, viewer_px=viewer_px) if len(named) >= 2
                     else default_blueprint(roots, extents, viewer_px=viewer_px))
    entry = first_recording_entry(source)
    stream = rr.RecordingStream(entry.application_id, recording_id=entry.recording_id,
                                send_properties=False)
    viewer = Viewer(recording=stream, width=width, height=height, blueprint=blueprint)
    stream.send_chunks(store.stream())
    stream.flush()
    _open_viewers.append(stream)
    viewer.display()
    return None
