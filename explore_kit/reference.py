"""The committed reference run in `results/`: where its files are and how to find them.

`results/` holds what `explore-kit reproduce` wrote with the paper preset (see
results/manifest.json for the command, commit, seeds and versions). Notebooks load it in
full mode instead of training for 20 minutes; `has_reference()` says whether it is there.
"""

from __future__ import annotations

from pathlib import Path

RESULTS_DIR = Path(__file__).resolve().parent.parent / "results"
"""The top-level results/ folder of a checkout."""


def has_reference() -> bool:
    """True if results/ holds a finished reference run (its manifest and summary)."""
    return (RESULTS_DIR / "manifest.json").is_file() and (RESULTS_DIR / "summary.json").is_file()


def run_folder(reward: str, seed: int = 0) -> Path:
    """results/<reward>_seed<seed>: log.csv, test.csv, best.pt of one reference run."""
    return RESULTS_DIR / f"{reward}_seed{seed}"


def policy_path(reward: str = "curiosity", seed: int = 0) -> Path:
    """The best policy of a reference run (the longest training episode, as in the paper)."""
    path = run_folder(reward, seed) / "best.pt"
    if not path.is_file():
        raise FileNotFoundError(
            f"No reference policy at '{path}': run 'make reproduce' or train one with "
            f"'explore-kit train --reward {reward} --out runs/{reward}'.")
    return path
