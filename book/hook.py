"""Kernel-side hook of the book build: `show_in_notebook` leaves a picture and files, not a viewer.

A static page cannot hold Rerun's notebook viewer (it streams the recording from a live kernel),
so while the book's notebooks run, each call (and `TrainingCurves.show`, notebook 08's live
curves) writes the recording to the site's `recordings/` folder and shows instead: its first
episode drawn by `explore_kit.show.snapshot` (where it has a map), a link to the `.rrd` and a
link to the book's offline viewer page (`viewer.html`, Rerun's web viewer served with the site). Installed by a first cell that book/build.py adds and removes again.
"""

from __future__ import annotations

import shutil
from pathlib import Path


def install(out_dir: str, prefix: str) -> None:
    """Replace `show_in_notebook` (in both modules that export it) and `TrainingCurves.show`."""
    import explore_kit.show.explorer_curves as explorer_curves
    import explore_kit.show.recording as recording
    import explore_kit.show.recording.notebook as notebook
    from explore_kit.show.snapshot import SnapshotError, snapshot
    from IPython.display import HTML, Image, display

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    count = [0]

    def save(stream, path, rrd: Path) -> None:
        """Write a stream's recording to `rrd`: a memory stream's buffered data (and anything
        logged later) go to the file; a file's stream is flushed and the file copied."""
        if path is None:
            stream.save(str(rrd))
            stream.flush()
        else:
            stream.flush()
            shutil.copyfile(path, rrd)

    def links(name: str, rrd: Path, caption: str) -> None:
        display(HTML(
            f'<p class="book-recording">{caption} '
            f'<a href="../viewer.html?rrd=recordings/{name}.rrd">Open it in Rerun\'s viewer</a> '
            f'(offline, served with this book) or download '
            f'<a href="../recordings/{name}.rrd" download>{name}.rrd</a> '
            f'({rrd.stat().st_size / 1e6:.1f} MB) for <code>rerun {name}.rrd</code>.</p>'))

    def next_name() -> str:
        count[0] += 1
        return f"{prefix}-{count[0]}"

    def show_in_notebook(recorder_or_path, blueprint=None, width=None, height=None) -> None:
        name = next_name()
        rrd = out / f"{name}.rrd"
        if isinstance(recorder_or_path, recording.Recorder):
            rec = recorder_or_path
            save(rec.stream, rec.path, rrd)
        else:
            shutil.copyfile(Path(recorder_or_path).expanduser(), rrd)
        png = out / f"{name}.png"
        try:
            snapshot(rrd, png)
            display(Image(filename=str(png)))
            caption = "The recording's first episode, drawn from the file by <code>explore-kit snapshot</code>."
        except SnapshotError:  # a recording without a map (curves only): no picture
            caption = "This recording holds no map, so no picture of it."
        links(name, rrd, caption)

    def show_curves(self, width: int = 800, height: int = 400) -> None:
        name = next_name()
        rrd = out / f"{name}.rrd"
        save(self.stream, self.path, rrd)
        links(name, rrd, "The training curves as a Rerun recording (curves only, so no picture).")

    recording.show_in_notebook = show_in_notebook
    notebook.show_in_notebook = show_in_notebook
    explorer_curves.TrainingCurves.show = show_curves
