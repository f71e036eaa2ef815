"""The checks of notebooks/06_generalization.ipynb's exercises (`check_ex_06_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import numpy as np

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, is_number, wrong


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
