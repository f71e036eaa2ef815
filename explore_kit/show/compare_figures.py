"""The figures of a comparison report: per map, the coverage curves and the explored-area bars.

`write_report` writes a whole report folder: the tables (`compare.write_tables`: compare.json,
.md, .csv) and, per map, coverage_<map>.png and bars_<map>.png.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt

from explore_kit.evaluate.compare import PolicySpec, write_tables
from explore_kit.show.figures import coverage_curves, explored_bars
from explore_kit.store.layout import map_slug


def save_compare_figures(out_dir, result: dict, outcomes: dict, policies: list[PolicySpec]) -> list[Path]:
    """Per map of `result` (a `compare.report`): coverage_<map>.png, every policy's mean
    explored area [m²] against step, and bars_<map>.png, its mean at the end; both with the
    map's bound. outcomes: {(label, map): compare.Outcome}. Returns the paths."""
    matplotlib.use("Agg")  # files only, no window (as the report has always been drawn)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for info in result["maps"]:
        m = info["map"]
        curves = {p.label: outcomes[(p.label, m)].curves_m2.reshape(-1, outcomes[(p.label, m)].curves_m2.shape[-1])
                  for p in policies}
        figures = {f"coverage_{map_slug(m)}.png": coverage_curves(curves, info["visible_m2"],
                                                                  title=f"explored area on {m}"),
                   f"bars_{map_slug(m)}.png": explored_bars([r for r in result["rows"] if r["map"] == m],
                                                            m, info["visible_m2"])}
        for name, fig in figures.items():
            fig.savefig(out / name, dpi=110)
            plt.close(fig)
            paths.append(out / name)
    return paths


def write_report(out_dir, result: dict, outcomes: dict, policies: list[PolicySpec], maps=None) -> list[Path]:
    """compare.md, compare.csv, compare.json and per map coverage_<map>.png and bars_<map>.png.
    (maps: unused, the report names its maps; kept for callers that pass it.)"""
    return write_tables(out_dir, result) + save_compare_figures(out_dir, result, outcomes, policies)
