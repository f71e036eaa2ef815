"""Kernel-side hook of the book build: `show_in_notebook` leaves a picture and files, not a viewer.

A static page cannot hold Rerun's notebook viewer (it streams the recording from a live kernel),
so while the book's notebooks run, each call writes the recording to the site's `recordings/`
folder and shows instead: its first episode drawn by `explore_kit.show.snapshot`, a link to the
`.rrd` and a link to the book's offline viewer page (`viewer.html`, Rerun's web viewer served
with the site). Installed by a first cell that book/build.py adds and removes again.
"""

from __future__ import annotations

import html
import shutil
from pathlib import Path


def install(out_dir: str, prefix: str) -> None:
    """Replace `show_in_notebook` (in both modules that export it) for this kernel."""
    import explore_kit.show.recording as recording
    import explore_kit.show.recording.notebook as notebook
    from explore_kit.show.snapshot import snapshot
    from IPython.display import HTML, Image, display

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    count = [0]

    def show_in_notebook(recorder_or_path, blueprint=None, width=None, height=None) -> None:
        count[0] += 1
        name = f"{prefix}-{count[0]}"
        rrd = out / f"{name}.rrd"
        if isinstance(recorder_or_path, recording.Recorder):
            rec = recorder_or_path
            if rec.path is None:
                # A memory recorder: its buffered data (and anything logged later) go to the file.
                rec.stream.save(str(rrd))
                rec.stream.flush()
            else:
                rec.flush()
                shutil.copyfile(rec.path, rrd)
        else:
            shutil.copyfile(Path(recorder_or_path).expanduser(), rrd)
        png = out / f"{name}.png"
        try:
            snapshot(rrd, png)
            display(Image(filename=str(png)))
            caption = "The recording's first episode, drawn from the file by <code>explore-kit snapshot</code>."
        except Exception as err:  # a recording without a map (curves only) has no picture
            caption = f"No picture of this recording ({html.escape(str(err))})."
        display(HTML(
            f'<p class="book-recording">{caption} '
            f'<a href="../viewer.html?rrd=recordings/{name}.rrd">Open it in Rerun\'s viewer</a> '
            f'(offline, served with this book) or download '
            f'<a href="../recordings/{name}.rrd" download>{name}.rrd</a> '
            f'({rrd.stat().st_size / 1e6:.1f} MB) for <code>rerun {name}.rrd</code>.</p>'))

    recording.show_in_notebook = show_in_notebook
    notebook.show_in_notebook = show_in_notebook
