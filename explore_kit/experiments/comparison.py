"""`explore-kit compare`, the whole command: expand the policies, run them from the same fixed
starts of every map, build the report and, with an out_dir, write its tables and figures.

The pieces: `explore_kit.evaluate.compare` (which policies, running them, the report and its
tables) and `explore_kit.show.compare_figures` (the figures).
"""

from __future__ import annotations

from explore_kit.config import EnvConfig
from explore_kit.evaluate.compare import expand_maps, expand_policies, report, run_compare
from explore_kit.show.compare_figures import write_report


def compare(policies, maps, episodes: int = 50, out_dir=None, config: EnvConfig | None = None,
            jobs: int | None = None, progress: bool = True) -> dict:
    """The whole command: expand, run, report; writes out_dir when given. Returns the report."""
    config = config if config is not None else EnvConfig()
    if not list(policies):
        raise ValueError("--policies names no policy: give baselines (random, spin, reflex, "
                         "wall, frontier), .pt files or folders of runs, comma-separated.")
    if not list(maps):
        raise ValueError("--maps names no map: give map names or YAML paths, comma-separated "
                         "(e.g. map2,real/tb3_sandbox).")
    maps = expand_maps(maps)
    specs = expand_policies(policies, config)
    outcomes = run_compare(specs, maps, episodes, config, jobs, progress)
    result = report(outcomes, specs, maps, config)
    if out_dir is not None:
        write_report(out_dir, result, outcomes, specs, maps)
    return result
