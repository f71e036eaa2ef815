"""The progress bars of a training or test loop: over episodes, or over a step budget."""

from __future__ import annotations

from tqdm.auto import tqdm


def progress_bar(iterable, enabled, desc: str):
    """A tqdm bar over `iterable` (enabled: True, False, or the bar's line number)."""
    if enabled is False or enabled is None:
        return iterable
    position = 0 if enabled is True else int(enabled)
    return tqdm(iterable, desc=desc, unit="ep", position=position, leave=True, dynamic_ncols=True)


def step_bar(total: int, done: int, enabled, desc: str):
    """A tqdm bar over a budget of `total` env steps, `done` of them taken already (a resumed
    run), advanced with `update(steps)`; None when not enabled (False or None)."""
    if enabled is False or enabled is None:
        return None
    position = 0 if enabled is True else int(enabled)
    return tqdm(total=total, initial=done, desc=desc, unit="step", position=position, leave=True,
                dynamic_ncols=True)
