"""Where a reproduction's files go: a run's folder, its test results, the baselines' results.

    out/curiosity_seed0/                  a training run (`run_dir`)
    out/curiosity_seed0/tests/best_map2.csv  its best.pt tested on Map-2 (`results_file`), curves in .npz
    out/baselines/frontier_map2.csv       a baseline on Map-2 (`baseline_results_file`)
"""

from __future__ import annotations

from pathlib import Path

from explore_kit.store.run_folder import BEST_FILE, BEST_PAPER_FILE, run_name

SELECTION_FILES = {"validation": BEST_FILE, "paper": BEST_PAPER_FILE}
"""Which file of a run holds the policy each selection rule picked."""
TESTS_DIR, BASELINES_DIR = "tests", "baselines"


def map_slug(map_name) -> str:
    """A file-name-safe name of a map: 'real/tb3_sandbox' -> 'real-tb3_sandbox'."""
    return Path(str(map_name)).with_suffix("").as_posix().strip("/").replace("/", "-").replace(".", "_")


def run_dir(out_dir, reward: str, seed: int) -> Path:
    """Folder of one training run inside a reproduction."""
    return Path(out_dir) / run_name(reward, seed)


def results_file(policy_file, map_name) -> Path:
    """Where the test episodes of a run's policy file on a map go (.csv, curves in .npz):
    run/best.pt on Map-2 -> run/tests/best_map2.csv."""
    policy_file = Path(policy_file)
    return policy_file.parent / TESTS_DIR / f"{policy_file.stem}_{map_slug(map_name)}.csv"


def selection_results_file(folder, selection: str, map_name) -> Path:
    """Where the test episodes of a run's policy picked by `selection` on a map go."""
    return results_file(Path(folder) / SELECTION_FILES[selection], map_name)


def baseline_results_file(out_dir, name: str, map_name) -> Path:
    """Where the test episodes of a baseline on a map go."""
    return Path(out_dir) / BASELINES_DIR / f"{name}_{map_slug(map_name)}.csv"
