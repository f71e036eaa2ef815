"""The kit's evaluation: a policy from every pose of a fixed start set, and the result files.

The start sets live in `explore_kit.world.starts`, one episode and its metrics in
`explore_kit.world.episodes`; here a policy runs through a whole set (`run_on_starts`) and its
episodes are saved as a CSV row each with the coverage curves beside it (`save_results`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.store.logs import CsvLog, read_log
from explore_kit.world.env import ExploreEnv
from explore_kit.world.episodes import MILESTONES, EpisodeResult, run_test_episode


def run_on_starts(policy, map_name, starts: np.ndarray, config: EnvConfig | None = None,
                  first_index: int = 0, seed: int = 0, recorder=None, root: str = "") -> list[EpisodeResult]:
    """`policy` from every pose in `starts`, one episode each, in one env of `map_name`, in
    the world config.sim names.

    Episode i uses seed seed + first_index + i for the policy's own randomness, so a set split
    over processes gives the same episodes as one run through it. With a recorder the map and
    every step go into it under `root` (episode i as episode first_index + i).
    """
    config = config if config is not None else EnvConfig()
    env = ExploreEnv(map_name, config, sim=config.sim)  # the world config.sim names
    if recorder is not None:
        recorder.log_map(env.map, root=root)
    try:
        results = []
        for i, start in enumerate(starts):
            result = run_test_episode(env, policy, start, seed=seed + first_index + i, recorder=recorder,
                                      episode=first_index + i, root=root)
            result.row = {"start": first_index + i, **result.row}
            results.append(result)
        return results
    finally:
        env.close()


def mean_explored_m2(results: list[EpisodeResult]) -> float:
    """Mean explored area [m²] of some episodes (the validation score)."""
    return float(np.mean([r.row["explored_m2"] for r in results]))


# --- saving results ---------------------------------------------------------------------------

RESULT_COLUMNS = ("start", "steps", "collided", "explored_m2", "explored_frac",
                  *(f"explored_m2_at_{m}" for m in MILESTONES), "free_m2")


def save_results(path: Path, results: list[EpisodeResult]) -> None:
    """Write episodes as `path` (.csv, one row each) and the coverage curves beside it (.npz,
    explored m² per step, (episodes, max_steps + 1))."""
    path = Path(path)
    log = CsvLog(path, columns=RESULT_COLUMNS)
    for result in results:
        log.write(result.row)
    log.close()
    np.savez_compressed(path.with_suffix(".npz"), curve_m2=np.stack([r.curve_m2 for r in results]))


def load_results(path: Path) -> tuple[list[dict], np.ndarray]:
    """The rows and curves (episodes, steps + 1) written by `save_results`.

    A curves file that is empty, cut, not an .npz or without its curves is a ValueError in one
    sentence naming it (never loaded with pickles)."""
    import zipfile  # here: the one function that reads an .npz back

    path = Path(path)
    rows, curves = read_log(path), path.with_suffix(".npz")
    try:
        with np.load(curves, allow_pickle=False) as data:
            return rows, data["curve_m2"]
    except FileNotFoundError:
        raise
    except (ValueError, OSError, EOFError, KeyError, AttributeError, zipfile.BadZipFile):
        raise ValueError(f"The coverage curves '{curves}' are empty or damaged (not an .npz "
                         f"file of curve_m2 written by the kit): run the test that wrote them "
                         f"again.") from None
