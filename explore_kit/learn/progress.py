"""The progress bar of a training or test loop."""

from __future__ import annotations

from tqdm.auto import tqdm


def progress_bar(iterable, enabled, desc: str):
    """A tqdm bar over `iterable` (enabled: True, False, or the bar's line number)."""
    if enabled is False or enabled is None:
        return iterable
    position = 0 if enabled is True else int(enabled)
    return tqdm(iterable, desc=desc, unit="ep", position=position, leave=True, dynamic_ncols=True)
