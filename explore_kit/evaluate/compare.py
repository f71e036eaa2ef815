"""Every policy from the same fixed starts of each map, with intervals (`explore-kit compare`).

A policy is a baseline name (random, spin, reflex, wall, frontier), a saved Q-network or learned
explorer (.pt), or a folder of training runs, which stands for the best policies of its runs
grouped by reward (`results` -> "curiosity" over its seeds and "extrinsic" over its seeds;
`results/explorer` -> "explorer" over its seeds). Any of them ending in "+veto"
(`results/explorer+veto`, `reflex+veto`) runs behind the frontier explorer's safety veto
(`evaluate.vetoed`).

For each map and policy the report gives the mean explored area [m²] with a 95 % interval.
For a group of runs the interval resamples both the training seeds and the start poses
(`intervals.two_way_mean_ci`), and the interquartile mean (IQM) of the per-seed means gets a
stratified-bootstrap interval, as rliable reports it. Every learned policy is compared with
every other policy: the difference of mean explored area, paired by start pose, with its
interval, and "decided" only when that interval excludes 0, it rests on at least
MIN_PAIRED_SAMPLES (10) paired starts (else "too few to decide") and, over the map's whole table
of comparisons, Holm's correction keeps the chance of any false verdict at 5 %; between two groups
of runs also the probability of improvement over seeds (its interval resamples the starts too,
`intervals.two_way_probability_of_improvement`). Beside every figure stands the map's bound:
the area a robot of this size could see from the reachable free space (`reachable.py`).

The report's tables are written by `write_tables`; its figures by
`explore_kit.show.compare_figures`; the whole command by `explore_kit.experiments.comparison`.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from explore_kit.config import EnvConfig, default_jobs
from explore_kit.evaluate.baselines import BASELINES, make_baseline
from explore_kit.evaluate.intervals import (MIN_PAIRED_SAMPLES, decided, holm_adjusted, iqm,  # noqa: F401
                                            stratified_bootstrap_ci, too_few, two_way_difference_test,
                                            two_way_mean_ci, two_way_probability_of_improvement)
from explore_kit.evaluate.protocol import run_on_starts
from explore_kit.evaluate.vetoed import VETO_SUFFIX, VetoedPolicy
from explore_kit.learn.policies import load_any_policy
from explore_kit.learn.runtime import set_torch_for_small_nets
from explore_kit.store.logs import format_row
from explore_kit.world.episodes import MILESTONES
from explore_kit.world.reachable import coverage_bound
from explore_kit.world.starts import START_SET_KINDS, load_start_set

CHUNK = 10
"""Starts per parallel task: small enough that a slow policy spreads over every core."""


@dataclass(frozen=True)
class PolicySpec:
    """One row of the comparison: a baseline, or one or more saved Q-networks (seeds)."""

    label: str
    """The name in tables and figures: 'reflex', 'curiosity', 'runs/cur0/best.pt', ..."""
    baseline: str | None = None
    """Baseline name, or None for a learned policy."""
    files: tuple[str, ...] = ()
    """The .pt files of a learned policy, one per training seed."""
    vetoed: bool = False
    """Run behind the frontier explorer's safety veto (`evaluate.vetoed`; a word ending '+veto')."""

    @property
    def learned(self) -> bool:
        return self.baseline is None


# --- which policies ---------------------------------------------------------------------------


def check_policy_file(path, config: EnvConfig) -> None:
    """ValueError in one sentence if `path` holds neither a Q-network of this env's sizes (one
    input per beam, 3 actions) nor a learned explorer for its scans, with finite weights."""
    load_any_policy(path, config)  # Q: one scan or k stacked (TrainConfig.memory); or an explorer


def _runs_by_reward(folder: Path, file_name: str) -> dict[str, list[str]]:
    """The run folders below `folder` (each with config.json and `file_name`), by reward."""
    groups: dict[str, list[str]] = {}
    for config_file in sorted(folder.glob("*/config.json")):
        policy = config_file.parent / file_name
        if policy.is_file():
            reward = json.loads(config_file.read_text()).get("reward", config_file.parent.name)
            groups.setdefault(reward, []).append(str(policy))
    return groups


def expand_policies(specs, config: EnvConfig | None = None, file_name: str = "best.pt",
                    suffix: str = "") -> list[PolicySpec]:
    """Turn the --policies words into PolicySpecs, checking every file.

    A folder of runs becomes one spec per reward over its seeds ('curiosity', 'extrinsic'),
    each with `file_name` of every run ("best.pt", or "best_paper.pt" for the paper's pick)
    and `suffix` added to its label; a run folder or a .pt file becomes one spec.
    ValueError (one sentence) for an unknown name, a missing or mismatched file.
    """
    config = config if config is not None else EnvConfig()
    out: list[PolicySpec] = []
    for spec in specs:
        if spec.endswith(VETO_SUFFIX) and spec != VETO_SUFFIX:  # the same policies, vetoed
            out += [replace(p, label=p.label + VETO_SUFFIX, vetoed=True)
                    for p in expand_policies([spec[:-len(VETO_SUFFIX)]], config, file_name, suffix)]
            continue
        path = Path(spec)
        if spec in BASELINES:
            out.append(PolicySpec(spec, baseline=spec))
        elif path.suffix == ".pt":
            if not path.is_file():
                raise FileNotFoundError(f"Policy file '{path}' does not exist.")
            check_policy_file(path, config)
            out.append(PolicySpec(str(path), files=(str(path),)))
        elif path.is_dir() and (path / file_name).is_file():
            check_policy_file(path / file_name, config)
            out.append(PolicySpec(path.name + suffix, files=(str(path / file_name),)))
        elif path.is_dir():
            groups = _runs_by_reward(path, file_name)
            if not groups:
                raise ValueError(f"Folder '{path}' holds no training runs (no */config.json "
                                 f"beside a {file_name}).")
            for reward, files in groups.items():
                for file in files:
                    check_policy_file(file, config)
                out.append(PolicySpec(reward + suffix, files=tuple(files)))
        else:
            raise ValueError(f"Unknown policy {spec!r}: use {', '.join(BASELINES)}, a .pt file "
                             f"or a folder of training runs (any of them with '{VETO_SUFFIX}' "
                             f"after it).")
    labels = [p.label for p in out]
    if len(set(labels)) != len(labels):
        raise ValueError(f"Two policies have the same name in {labels}: give each only once.")
    return out


def expand_maps(words) -> list[str]:
    """The --maps words with each folder replaced by the map files (*.yaml) in it, sorted;
    ValueError in one sentence for a folder that holds none."""
    out = []
    for word in words:
        folder = Path(word)
        if folder.is_dir():
            files = sorted(str(p) for p in folder.glob("*.yaml"))
            if not files:
                raise ValueError(f"Folder '{folder}' holds no map files (*.yaml).")
            out.extend(files)
        else:
            out.append(word)
    return out


# --- running ----------------------------------------------------------------------------------


def _make_policy(spec: PolicySpec, file_index: int, config: EnvConfig):
    if spec.baseline is not None:
        policy = make_baseline(spec.baseline, config)
    else:
        policy = load_any_policy(spec.files[file_index], config, name=spec.label)
    return VetoedPolicy(policy, config) if spec.vetoed else policy


def _run_chunk(task):
    """One pool task: a policy (one seed of it) from a slice of a map's start set."""
    spec, file_index, map_name, first, n, config = task
    set_torch_for_small_nets()
    starts = load_start_set(map_name, "test", config)[first:first + n]
    results = run_on_starts(_make_policy(spec, file_index, config), map_name, starts, config,
                            first_index=first)
    return task, [(r.row, r.curve_m2) for r in results]


@dataclass
class Outcome:
    """All episodes of one policy on one map: (runs, starts) arrays."""

    explored_m2: np.ndarray
    steps: np.ndarray
    collided: np.ndarray
    milestones_m2: dict
    """{50: (runs, starts) array, 100: ..., ...}: explored m² at each milestone."""
    curves_m2: np.ndarray
    """(runs, starts, max_steps + 1) explored m² after each step."""


def run_compare(policies: list[PolicySpec], maps, episodes: int, config: EnvConfig | None = None,
                jobs: int | None = None, progress: bool = True) -> dict:
    """Run every policy (every seed of it) from the first `episodes` starts of each map. A small
    map whose start set holds fewer than the usual 50 (it had room for no more) runs all of
    its own, and a line on stderr says how many; asking a full set for more is refused.

    Returns {(label, map): Outcome}. Work is split into tasks of CHUNK starts, run in `jobs`
    processes (default one per core); the episodes do not depend on the split.
    """
    config = config if config is not None else EnvConfig()
    if episodes < 1:
        raise ValueError(f"--episodes must be at least 1, got {episodes}.")
    per_map = {}
    for map_name in maps:
        available = len(load_start_set(map_name, "test", config))
        if available >= START_SET_KINDS["test"] and episodes > available:
            raise ValueError(f"--episodes must be between 1 and {available} (the start set of "
                             f"{map_name}), got {episodes}.")
        per_map[map_name] = min(episodes, available)
        if available < episodes:
            print(f"explore_kit: map '{map_name}' has room for {available} fixed starts, not "
                  f"{episodes}: every policy runs those {available} there.", file=sys.stderr)
    tasks = [(spec, i, map_name, first, min(CHUNK, per_map[map_name] - first), config)
             for map_name in maps for spec in policies
             for i in range(max(1, len(spec.files))) for first in range(0, per_map[map_name], CHUNK)]
    jobs = jobs or default_jobs()
    collected: dict = {}
    if jobs == 1:
        done = map(_run_chunk, tasks)
        pool = None
    else:
        pool = mp.get_context("spawn").Pool(min(jobs, len(tasks)))
        done = pool.imap_unordered(_run_chunk, tasks)
    if progress:
        done = tqdm(done, total=len(tasks), desc="compare", unit="task")
    try:
        for (spec, i, map_name, first, _, _), episodes_done in done:
            collected.setdefault((spec.label, map_name), {}).setdefault(i, {})[first] = episodes_done
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    # {run: {first start: [(row, curve), ...]}} -> runs in order, each its episodes in order
    return {key: outcome([[item for first in sorted(chunks) for item in chunks[first]]
                          for _, chunks in sorted(by_run.items())])
            for key, by_run in collected.items()}


def outcome(runs: list[list[tuple[dict, np.ndarray]]]) -> Outcome:
    """Stack runs (each a list of (row, curve) episodes on the same starts) into an Outcome."""

    def column(key):
        return np.array([[row[key] for row, _ in run] for run in runs], dtype=np.float64)

    return Outcome(explored_m2=column("explored_m2"), steps=column("steps"),
                   collided=column("collided"),
                   milestones_m2={m: column(f"explored_m2_at_{m}") for m in MILESTONES},
                   curves_m2=np.array([[curve for _, curve in run] for run in runs]))


# --- the report -------------------------------------------------------------------------------


def summary_row(label: str, map_name, outcome: Outcome, bound: dict) -> dict:
    """One row of compare.json: counts, means and intervals of one policy on one map."""
    mean, low, high = two_way_mean_ci(outcome.explored_m2)
    runs, starts = outcome.explored_m2.shape
    row = {
        "map": str(map_name), "policy": label, "runs": runs, "episodes": runs * starts,
        "steps_mean": float(outcome.steps.mean()), "collisions": int(outcome.collided.sum()),
        "explored_m2_mean": mean, "explored_m2_ci_low": low, "explored_m2_ci_high": high,
        "explored_frac_mean": mean / bound["free_m2"],
        "explored_of_visible": mean / bound["visible_m2"],
    }
    for m, values in outcome.milestones_m2.items():
        row[f"explored_m2_at_{m}"] = float(values.mean())
    if runs > 1:  # across training seeds: IQM of per-seed means, stratified bootstrap
        per_seed = outcome.explored_m2.mean(axis=1)
        point, lo, hi = stratified_bootstrap_ci(per_seed, iqm)
        row.update(iqm_m2=point, iqm_ci_low=lo, iqm_ci_high=hi)
    return row


FAMILY_ALPHA = 0.05
"""The family-wise error rate [0, 1] of each map's table of comparisons (Holm-Bonferroni)."""


def comparisons(outcomes: dict, policies: list[PolicySpec], map_name) -> list[dict]:
    """Each learned policy against every other policy on one map (see the module docstring).

    A comparison is decided when its 95 % interval excludes 0, it rests on at least
    MIN_PAIRED_SAMPLES starts ("paired_samples") and its Holm-adjusted p-value over the map's
    whole table is at most FAMILY_ALPHA ("decided_alone": the interval and the count alone, as
    if it were the only comparison made)."""
    rows = []
    for i, first in enumerate(policies):
        for second in policies[i + 1:]:
            if not (first.learned or second.learned):
                continue  # two baselines: not the question
            a, b = (first, second) if first.learned else (second, first)
            x, y = outcomes[(a.label, map_name)].explored_m2, outcomes[(b.label, map_name)].explored_m2
            diff, low, high, p = two_way_difference_test(x, y)
            starts = x.shape[1]
            row = {"map": str(map_name), "a": a.label, "b": b.label, "diff_m2": diff,
                   "diff_ci_low": low, "diff_ci_high": high, "p_value": p, "paired_samples": starts,
                   "decided_alone": decided(low, high, starts)}
            if x.shape[0] > 1 or y.shape[0] > 1:
                poi, plo, phi = two_way_probability_of_improvement(x, y)
                row.update(poi=poi, poi_ci_low=plo, poi_ci_high=phi)
            rows.append(row)
    for row, p_holm in zip(rows, holm_adjusted([r["p_value"] for r in rows])):
        row["p_holm"] = float(p_holm)
        row["decided"] = bool(row["decided_alone"] and p_holm <= FAMILY_ALPHA)
    return rows


def paired_comparison(a_m2, b_m2, a: str = "a", b: str = "b") -> dict:
    """One comparison row of `a` against `b`, alone (no Holm), with the keys `verdict` reads:
    explored m² paired by start, each (starts,) or (runs, starts) on the same starts, the
    difference's 95 % interval resampling starts (and runs), "paired_samples" the starts.
    ValueError in one sentence if the two hold different starts."""
    x, y = np.atleast_2d(np.asarray(a_m2, dtype=np.float64)), np.atleast_2d(np.asarray(b_m2, dtype=np.float64))
    diff, low, high, p = two_way_difference_test(x, y)
    starts = x.shape[1]
    alone = decided(low, high, starts)
    return {"a": str(a), "b": str(b), "diff_m2": diff, "diff_ci_low": low, "diff_ci_high": high,
            "p_value": p, "paired_samples": starts, "decided_alone": alone, "decided": alone}


def verdict(row: dict) -> str:
    """'a explores more', 'b explores more', 'not decided' (with "after Holm" when the
    interval alone would decide) or, from fewer than MIN_PAIRED_SAMPLES paired starts, "too
    few to decide (n = 3 paired samples; 10 needed)", from a comparison row (rows written
    before "paired_samples" was kept are read by their interval and Holm alone)."""
    if row.get("paired_samples") is not None and too_few(int(row["paired_samples"])):
        return too_few(int(row["paired_samples"]))
    if not row["decided"]:
        return "not decided after Holm" if row.get("decided_alone") else "not decided"
    return f"{row['a'] if row['diff_m2'] > 0 else row['b']} explores more"


def report(outcomes: dict, policies: list[PolicySpec], maps, config: EnvConfig | None = None) -> dict:
    """compare.json's content: rows per map and policy, the maps' bounds, the comparisons."""
    config = config if config is not None else EnvConfig()
    bounds = {str(m): coverage_bound(m, config) for m in maps}
    return {
        "maps": [{"map": str(m), "free_m2": bounds[str(m)]["free_m2"],
                  "reachable_m2": bounds[str(m)]["reachable_m2"],
                  "visible_m2": bounds[str(m)]["visible_m2"],
                  "visible_turning_m2_mean": bounds[str(m)]["visible_turning_m2_mean"]}
                 for m in maps],
        "rows": [summary_row(p.label, m, outcomes[(p.label, m)], bounds[str(m)])
                 for m in maps for p in policies],
        "comparisons": [c for m in maps for c in comparisons(outcomes, policies, m)],
    }


def markdown(result: dict) -> str:
    """The tables of a report: per map, one line per policy, then the decided / not decided list."""
    lines = []
    for info in result["maps"]:
        m = info["map"]
        lines += [f"### {m}: free {info['free_m2']:.1f} m², reachable {info['reachable_m2']:.1f} m², "
                  f"visible from there (the bound) {info['visible_m2']:.1f} m²; without passing a gap "
                  f"too narrow to turn in, {info['visible_turning_m2_mean']:.1f} m² (mean over starts)", "",
                  "| policy | seeds | episodes | explored m², mean [95 % CI] | IQM over seeds [95 % CI] "
                  "| % of bound | at 100 / 200 steps | collisions | mean steps |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in (r for r in result["rows"] if r["map"] == m):
            iqm_text = (f"{r['iqm_m2']:.1f} [{r['iqm_ci_low']:.1f}, {r['iqm_ci_high']:.1f}]"
                        if "iqm_m2" in r else "–")
            lines.append(
                f"| {r['policy']} | {r['runs']} | {r['episodes']} | {r['explored_m2_mean']:.1f} "
                f"[{r['explored_m2_ci_low']:.1f}, {r['explored_m2_ci_high']:.1f}] | {iqm_text} | "
                f"{100 * r['explored_of_visible']:.0f} % | {r['explored_m2_at_100']:.1f} / "
                f"{r['explored_m2_at_200']:.1f} | {r['collisions']} / {r['episodes']} | "
                f"{r['steps_mean']:.0f} |")
        pairs = [c for c in result["comparisons"] if c["map"] == m]
        if pairs:
            lines += ["", f"Verdicts: decided when the interval excludes 0 and the Holm-adjusted p-value "
                      f"over this map's {len(pairs)} comparisons is at most {FAMILY_ALPHA} (family-wise).",
                      "", "| comparison | difference m² [95 % CI] | P(a > b) over seeds [95 % CI] "
                      "| p (Holm) | verdict |", "|---|---|---|---|---|"]
            for c in pairs:
                poi = (f"{c['poi']:.2f} [{c['poi_ci_low']:.2f}, {c['poi_ci_high']:.2f}]"
                       if "poi" in c else "–")
                p_holm = f"{c['p_holm']:.3f}" if "p_holm" in c else "–"
                lines.append(f"| {c['a']} − {c['b']} | {c['diff_m2']:+.1f} [{c['diff_ci_low']:+.1f}, "
                             f"{c['diff_ci_high']:+.1f}] | {poi} | {p_holm} | {verdict(c)} |")
        lines.append("")
    return "\n".join(lines)


def write_tables(out_dir, result: dict) -> list[Path]:
    """compare.json, compare.md and compare.csv of a report into `out_dir`; returns the paths.
    (The figures beside them: `explore_kit.show.compare_figures`.)"""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "compare.json").write_text(json.dumps(result, indent=2) + "\n")
    (out / "compare.md").write_text(markdown(result) + "\n")
    columns = list(result["rows"][0])
    extra = [k for r in result["rows"] for k in r if k not in columns]
    columns += list(dict.fromkeys(extra))
    csv = [",".join(columns)] + [format_row({c: r.get(c, float("nan")) for c in columns}, columns)
                                 for r in result["rows"]]
    (out / "compare.csv").write_text("\n".join(csv) + "\n")
    return [out / "compare.json", out / "compare.md", out / "compare.csv"]
