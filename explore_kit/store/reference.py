"""The committed reference run in `results/`: where its files are and how to find them.

`results/` holds what `explore-kit reproduce` wrote with the paper preset (see
results/manifest.json for the command, commit, seeds and versions). Notebooks load it in
full mode instead of training for hours; `has_reference()` says whether it is there.

The environment variable `EXPLORE_KIT_RESULTS` points the notebooks (and everything else
that reads `RESULTS_DIR`) at another reproduce folder, e.g. a small one made with
`explore-kit reproduce --quick --seeds 0,1 --out /tmp/ref`:

    EXPLORE_KIT_RESULTS=/tmp/ref jupyter lab notebooks/

It is read once, when this module is imported. A handout (`explore-kit handout`) carries the
part of results/ its notebooks read, marked by HANDOUT_MARKER; a kit installed without a checkout
finds it from the working directory (a notebook's folder) upward.
"""

from __future__ import annotations

import os
from pathlib import Path

from explore_kit.store.run_folder import BEST_FILE, run_name

RESULTS_ENV_VAR = "EXPLORE_KIT_RESULTS"
"""Environment variable: a reproduce folder to use instead of the checkout's results/."""

HANDOUT_MARKER = "handout.json"
"""The file `explore-kit handout` writes into the handout's results/ (what was copied, from where)."""

_CHECKOUT = Path(__file__).resolve().parents[2]   # the repository, when the kit runs from a checkout


def find_results_dir(start: Path | None = None) -> Path:
    """$EXPLORE_KIT_RESULTS if set; else the checkout's results/; else the first results/ holding
    HANDOUT_MARKER in `start` (default: the working directory) or a folder above it; else the
    checkout's path, which then does not exist (`has_reference()` is False)."""
    if os.environ.get(RESULTS_ENV_VAR):
        return Path(os.environ[RESULTS_ENV_VAR]).expanduser().resolve()
    checkout = _CHECKOUT / "results"
    if (_CHECKOUT / "pyproject.toml").is_file() and checkout.is_dir():
        return checkout
    try:
        here = Path(start or Path.cwd()).resolve()
    except OSError:   # the working directory was deleted
        return checkout
    for folder in (here, *here.parents):
        if (folder / "results" / HANDOUT_MARKER).is_file():
            return folder / "results"
    return checkout


RESULTS_DIR = find_results_dir()
"""The reference run: $EXPLORE_KIT_RESULTS if set, else the top-level results/ of a checkout,
else a handout's results/ found from the working directory upward (see `find_results_dir`)."""

REQUIRED_FILES = ("manifest.json", "summary.json", "compare.json")
"""What a finished reference run of the current layout holds at its top level (compare.json:
the kit's protocol, which older reproductions did not write)."""


def has_reference() -> bool:
    """True if RESULTS_DIR holds a finished reference run of the current layout: its manifest,
    summary.json and compare.json, and the per-run tests/ folder of seed 0."""
    return (all((RESULTS_DIR / name).is_file() for name in REQUIRED_FILES)
            and (run_folder("curiosity", 0) / "tests").is_dir())


def run_folder(reward: str, seed: int = 0) -> Path:
    """RESULTS_DIR/<reward>_seed<seed>: log.csv, validation.csv, best.pt, best_paper.pt, last.pt
    and tests/ of one reference run."""
    return RESULTS_DIR / run_name(reward, seed)


def policy_path(reward: str = "curiosity", seed: int = 0) -> Path:
    """The validation-selected policy of a reference run (`best.pt`): the greedy policy that
    explored the most area on Map-1's validation starts. The paper's pick, the weights of the
    longest training episode, is `best_paper.pt` in the same folder."""
    path = run_folder(reward, seed) / BEST_FILE
    if not path.is_file():
        raise FileNotFoundError(
            f"No reference policy at '{path}': run 'make reproduce' or train one with "
            f"'explore-kit train --reward {reward} --out runs/{reward}'.")
    return path
