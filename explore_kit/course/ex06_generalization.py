"""The checks of notebooks/06_generalization.ipynb's exercises (`check_ex_06_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_int, is_number, wrong


@exercise_check
def check_ex_06_1(answer, explored: dict):
    """The weights file whose episodes explored the most on average."""
    if answer is None:
        return False, NOT_DONE
    if answer not in explored:
        return False, f"{answer!r}: answer one of {sorted(explored)}"
    best = max(float(np.mean(v)) for v in explored.values())
    if float(np.mean(explored[answer])) < best:
        name = max(explored, key=lambda n: float(np.mean(explored[n])))
        return wrong(f"{answer} explored {np.mean(explored[answer]):.1f} m² on average; another file explored more",
                     hint="compare the three means printed above (max over ex1 by each file's mean)",
                     answer=f"{name} ({best:.1f} m² on average)")
    return True, f"{answer}: {best:.1f} m² on average"


@exercise_check
def check_ex_06_2(answer, test_runs: dict):
    """The correlation of steps and explored area over all test episodes of both rewards."""
    if answer is None:
        return False, NOT_DONE
    episodes = [row for runs in test_runs.values() for rows in runs for row in rows]
    expected = float(np.corrcoef([r["steps"] for r in episodes], [r["explored_m2"] for r in episodes])[0, 1])
    if not is_number(answer):
        return False, f"{answer!r} is not one number (np.corrcoef gives a matrix: take its [0, 1])"
    if not -1 <= answer <= 1:
        return False, f"{answer!r} is not a correlation (one number in [-1, 1])"
    if abs(answer - expected) > 1e-6:
        return wrong(f"{answer!r} is not the correlation over the {len(episodes)} episodes",
                     hint="every test episode of both rewards and all seeds, one list of steps and one of explored_m2",
                     answer=f"{expected:.4f}")
    return True, f"{expected:.2f} over {len(episodes)} episodes"


@exercise_check
def check_ex_06_3(answer, report: dict, baseline_names, map_name: str = "real/tb3_sandbox"):
    """(the baseline that explored the most on the real map, whether curiosity vs it is decided)."""
    if answer is None or None in answer:
        return False, NOT_DONE
    best_name, decided = answer
    rows = [r for r in report["rows"] if r["map"] == map_name and r["policy"] in baseline_names]
    expected = max(rows, key=lambda r: r["explored_m2_mean"])["policy"]
    if not isinstance(decided, (bool, np.bool_)):
        return False, f"the second part, {decided!r}, is not True or False"
    c = next(c for c in report["comparisons"] if c["map"] == map_name and c["a"] == "curiosity" and c["b"] == expected)
    answer_text = (f"{expected}; curiosity − {expected}: {c['diff_m2']:+.1f} m² [{c['diff_ci_low']:+.1f}, "
                   f"{c['diff_ci_high']:+.1f}], {'decided' if c['decided'] else 'not decided'}")
    if best_name != expected:
        return wrong(f"{best_name!r} is not the baseline that explored the most on {map_name}",
                     hint=f"among the baselines' rows of {map_name}, the largest explored_m2_mean", answer=answer_text)
    if bool(decided) is not bool(c["decided"]):
        return wrong(f"the baseline is right; whether curiosity − {expected} is decided is not",
                     hint="find the comparison's interval in the table: decided means the interval does not hold 0",
                     answer=answer_text)
    return True, f"{expected}; curiosity − {expected} is {'decided' if c['decided'] else 'not decided'}"


# --- what the notebook's sections share, memoised so that each section can bind it again -------


def side_by_side_recorder(path):
    """The Map-2 test recording of both best policies, as `explore-kit reproduce` writes it."""
    from explore_kit.show.recording import Recorder

    return Recorder(path, properties={"map": "map2", "reward": "both"}, blueprint="side_by_side")


_RUNS: dict = {}


def runs(quick: bool, retrain: bool = False, train_episodes: int = 150) -> SimpleNamespace:
    """What the notebook tests and reads, as attributes: mode ("reference run", "quick" or
    "short training"), cfg, seeds, maps, out (the runs' folder), summary (summary.json),
    report (compare.json's content), baselines, outcomes ({(label, map): compare.Outcome}),
    train_runs and test_runs (`figures.load_reproduction`), eval_episodes, same_machine,
    rrd (the side-by-side recording) and scratch (quick mode's temporary folder, else None).

    The reference run (`reference.RESULTS_DIR`) unless `retrain` or it is missing; then quick
    mode trains 1 seed x 2 rewards (`config.quick()`) into a temporary folder and runs
    `compare` on 3 starts of Map-2 and the sandbox, and full mode trains `train_episodes`
    episodes per run into runs/ (reused by notebook 05). Memoised by arguments; made again
    when its folder is gone."""
    if not is_int(train_episodes) or train_episodes < 1:
        raise ValueError(f"train_episodes must be an int >= 1, not {train_episodes!r}.")
    key = (bool(quick), bool(retrain), int(train_episodes))
    if key not in _RUNS or not Path(_RUNS[key].out).is_dir():
        _RUNS[key] = _load_runs(*key)
    return _RUNS[key]


def _load_runs(quick: bool, retrain: bool, train_episodes: int) -> SimpleNamespace:
    import dataclasses
    import hashlib
    import json
    import tempfile

    from explore_kit import config
    from explore_kit.evaluate import baselines, compare
    from explore_kit.experiments import reproduce
    from explore_kit.learn import train
    from explore_kit.show import figures
    from explore_kit.store import reference
    from explore_kit.store.manifest import versions_differ

    use_reference = reference.has_reference() and not retrain
    scratch = None
    base = reproduce.BASELINE_NAMES
    if quick and not use_reference:
        mode, cfg, seeds, maps = "quick", config.quick(), (0,), ("map2", "real/tb3_sandbox")
        scratch = tempfile.TemporaryDirectory(prefix="explore_kit_06_")   # removed when the kernel stops
        out = Path(scratch.name)
        # Train and test the two picks on Map-2 (the paper's protocol needs them); the baselines
        # and the real map run in `compare` below.
        summary = reproduce.reproduce(out, seeds=seeds, config=cfg, jobs=1, maps=("map2",), baselines=(),
                                      recorder_factory=side_by_side_recorder)
        specs = (compare.expand_policies(list(base) + [str(out)], cfg.env)
                 + compare.expand_policies([str(out)], cfg.env, file_name=train.BEST_PAPER_FILE, suffix=" (paper pick)"))
        outcomes = compare.run_compare(specs, maps, cfg.eval_episodes, cfg.env, jobs=1, progress=False)
        report = compare.report(outcomes, specs, maps, cfg.env)
    else:
        if use_reference:
            mode, out = "reference run", reference.RESULTS_DIR
            cfg = config.from_dict(json.loads((out / "manifest.json").read_text())["config"])   # the run's own preset
            summary = json.loads((out / "summary.json").read_text())
            seeds = tuple(summary["seeds"])
        else:
            mode = "short training"
            paper = config.paper()
            decay = round(paper.agent.epsilon_decay_episodes * train_episodes / paper.episodes)
            cfg = dataclasses.replace(paper, episodes=train_episodes,
                                      agent=dataclasses.replace(paper.agent, epsilon_decay_episodes=decay))
            seeds = (0, 1)
            digest = hashlib.sha1(json.dumps(cfg.to_dict(), sort_keys=True).encode()).hexdigest()[:8]
            out = Path("runs") / f"notebooks_{train_episodes}ep_{digest}"  # the folder notebook 05 uses
            print(f"No reference run in {reference.RESULTS_DIR} (or retrain): a SHORT training of "
                  f"{train_episodes} episodes per run (the paper: {paper.episodes}) into {out}; "
                  f"finished runs are reused.")
            summary = reproduce.reproduce(out, seeds=seeds, config=cfg, resume=True,
                                          recorder_factory=side_by_side_recorder)
        report = json.loads((out / "compare.json").read_text())
        maps = tuple(m["map"] for m in report["maps"])
        base = tuple(r["policy"] for r in report["rows"] if r["map"] == maps[0] and r["policy"] in baselines.BASELINES)
        # The episodes behind compare.json, from the test files reproduce wrote.
        _, outcomes = reproduce.kit_outcomes(out, seeds, maps, base)
    train_runs, test_runs = figures.load_reproduction(out)     # test_runs: the paper's picks on Map-2
    return SimpleNamespace(mode=mode, cfg=cfg, seeds=seeds, maps=maps, out=Path(out), summary=summary,
                           report=report, baselines=tuple(base), outcomes=outcomes, train_runs=train_runs,
                           test_runs=test_runs, eval_episodes=summary["eval_episodes"],
                           same_machine=not versions_differ(out), rrd=Path(out) / "test_map2.rrd", scratch=scratch)


def one_map(report: dict, map_name: str, pair_filter=lambda c: True) -> dict:
    """The part of a compare report about one map, with only the comparisons `pair_filter`
    keeps: what `compare.markdown` takes."""
    return {"maps": [m for m in report["maps"] if m["map"] == map_name],
            "rows": [r for r in report["rows"] if r["map"] == map_name],
            "comparisons": [c for c in report["comparisons"] if c["map"] == map_name and pair_filter(c)]}


def key_pair(c: dict) -> bool:
    """The comparisons worth reading: each validation pick against everything that is not a
    paper pick, and each against its own paper pick."""
    return (c["a"] in ("curiosity", "extrinsic") and "paper pick" not in c["b"]) or c["b"] == c["a"] + " (paper pick)"


def comparison(report: dict, map_name: str, a: str, b: str) -> dict:
    """The comparison row of `a` against `b` on `map_name`; ValueError in one sentence if absent."""
    for c in report["comparisons"]:
        if c["map"] == map_name and c["a"] == a and c["b"] == b:
            return c
    raise ValueError(f"The report holds no comparison of {a!r} against {b!r} on {map_name!r}.")


def say(c: dict) -> str:
    """One line of a comparison row: the difference [m²] with its interval, P(a > b) over seeds
    where there is one, and `compare.verdict`."""
    from explore_kit.evaluate import compare

    poi = f"; P(a > b) over seeds {c['poi']:.2f}" if "poi" in c else ""
    return (f"{c['a']} − {c['b']}: {c['diff_m2']:+.1f} m² [{c['diff_ci_low']:+.1f}, {c['diff_ci_high']:+.1f}]{poi} "
            f"→ {compare.verdict(c)}")


def ex1_verdict(explored: dict) -> str:
    """Exercise 1's line: the two files with the highest mean explored area [m²], the paired
    difference over their starts with its interval and `compare.verdict` ("too few to decide"
    below intervals.MIN_PAIRED_SAMPLES starts)."""
    from explore_kit.evaluate import compare

    ranked = sorted(explored, key=lambda n: float(np.mean(explored[n])), reverse=True)
    if len(ranked) < 2:
        raise ValueError(f"Exercise 1 compares at least two weights files, got {ranked}.")
    c = compare.paired_comparison(explored[ranked[0]], explored[ranked[1]], ranked[0], ranked[1])
    return (f"{ranked[0]} − {ranked[1]}: {c['diff_m2']:+.1f} m² [{c['diff_ci_low']:+.1f}, {c['diff_ci_high']:+.1f}] "
            f"over {c['paired_samples']} starts of one seed → {compare.verdict(c)}")


def cleanup() -> int:
    """Remove the temporary folders quick mode trained into (none with the reference run) and
    forget them; returns how many were removed. Loads nothing."""
    removed = 0
    for key, loaded in list(_RUNS.items()):
        if loaded.scratch is not None:
            loaded.scratch.cleanup()
            del _RUNS[key]
            removed += 1
    return removed
