"""Small helpers the notebooks share, kept here so each is written once."""

from __future__ import annotations

import inspect

from IPython.display import Markdown, display


def show_source(obj, lines: tuple[int, int] | None = None) -> None:
    """Show the source of a library function or class in the notebook, as highlighted Python.

    lines: (first, stop) to show only those lines of the source (0-based, stop excluded).
    """
    source = inspect.getsource(obj)
    if lines is not None:
        source = "\n".join(source.splitlines()[lines[0]:lines[1]])
    display(Markdown(f"```python\n{source.rstrip()}\n```"))
