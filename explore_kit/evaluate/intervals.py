"""Interval estimates for the kit's evaluation, computed as rliable computes them.

rliable (Agarwal et al., "Deep RL at the Edge of the Statistical Precipice", NeurIPS 2021)
reports an aggregate score with a 95 % percentile bootstrap interval, the interquartile mean
(IQM) as the aggregate, a *stratified* bootstrap (runs are resampled within each task) and the
probability of improvement P(X > Y). This module does the same with numpy alone:

- `mean_ci`: mean over episodes with a percentile bootstrap interval;
- `iqm`: the interquartile mean, as rliable's `metrics.aggregate_iqm`;
- `stratified_bootstrap_ci`: any statistic of a (runs, tasks) array, as rliable's
  `StratifiedBootstrap` + `get_interval_estimates(method="percentile")`;
- `probability_of_improvement`: as rliable's `metrics.probability_of_improvement`, with the
  interval of its `StratifiedIndependentBootstrap`;
- `difference_ci`: a paired or unpaired difference of means, and `decided`: does an
  interval exclude 0, from at least MIN_PAIRED_SAMPLES paired samples (`too_few` says
  when not)?
- `two_way_difference_test`, `bootstrap_p_value` and `holm_adjusted`: a p-value per
  comparison, and Holm's correction over a table of them (family-wise error control).

In the kit a "task" is a map and a "run" is an episode of the fixed start set (or a training
seed); scores are explored areas [m²], so every interval is in m² too.

Why not call rliable itself: it needs scipy, arch, pandas, statsmodels and seaborn (about a
dozen packages), none of which the kit needs otherwise, and its bootstrap draws from numpy's
global random state. The few lines here give the same numbers (tests/test_intervals.py
compares them with rliable when it is installed), draw from their own seeded generator, and
keep the kit's dependencies as they are.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

DEFAULT_BOOT = 5000
"""Bootstrap resamples of `mean_ci` and `difference_ci` (vectorised, so cheap)."""


# --- small helpers --------------------------------------------------------------------------


def _as_1d(values, name: str = "values") -> np.ndarray:
    """A non-empty, finite float64 vector, or a ValueError naming `name`."""
    array = np.asarray(values, dtype=np.float64).ravel()
    if array.size == 0:
        raise ValueError(f"{name} is empty: an interval needs at least one value.")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} holds NaN or infinity.")
    return array


def _as_runs_by_tasks(scores, name: str = "scores") -> np.ndarray:
    """A (runs, tasks) float64 array: a vector is one task; ValueError if empty or not finite."""
    array = np.asarray(scores, dtype=np.float64)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[0] == 0 or array.shape[1] == 0:
        raise ValueError(f"{name} must be a non-empty (runs, tasks) array, "
                         f"got shape {array.shape}.")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} holds NaN or infinity.")
    return array


def _check_confidence(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie strictly between 0 and 1, got {confidence}.")
    return float(confidence)


def percentile_interval(samples: np.ndarray, confidence: float = 0.95):
    """(low, high): the central `confidence` part of bootstrap `samples` along axis 0.

    The percentile method, with numpy's linear interpolation, as arch's `conf_int` does it.
    """
    tail = 100.0 * (1.0 - _check_confidence(confidence)) / 2.0
    low, high = np.percentile(samples, [tail, 100.0 - tail], axis=0)
    return low, high


def _resample_means(values: np.ndarray, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """Means of `n_boot` resamples (with replacement) of the rows of `values` (n, k) -> (n_boot, k).

    Each resample is held as counts (how often each row was drawn), so the means are one
    matrix product instead of an (n_boot, n, k) array.
    """
    n = values.shape[0]
    picks = rng.integers(0, n, size=(n_boot, n))
    flat = (np.arange(n_boot)[:, None] * n + picks).ravel()
    counts = np.bincount(flat, minlength=n_boot * n).reshape(n_boot, n)
    return counts @ values / n


# --- mean over episodes -----------------------------------------------------------------------


def mean_ci(values, confidence: float = 0.95, n_boot: int = DEFAULT_BOOT, seed: int = 0):
    """(mean, low, high): the mean of `values` with a percentile bootstrap interval.

    `values` (n,) gives floats; (n, k), e.g. coverage curves of n episodes over k steps, gives
    three (k,) arrays, one interval per column, with the rows (episodes) resampled together.

    Why a percentile bootstrap and not a t interval: explored areas are bounded and skewed
    (an episode that collides early explores almost nothing), so the t interval's normal
    approximation is shaky for 50 episodes and can even reach below 0 m²; the bootstrap
    interval always lies within the data's range, and it is the method rliable uses, so all
    intervals of the kit are made one way. With n = 1 the interval is the value itself.
    """
    array = np.asarray(values, dtype=np.float64)
    column = array.ndim <= 1
    array = _as_1d(array)[:, None] if column else array
    if array.ndim != 2 or array.shape[0] == 0 or not np.isfinite(array).all():
        raise ValueError(f"values must be a non-empty finite (n,) or (n, k) array, "
                         f"got shape {np.shape(values)}.")
    means = _resample_means(array, n_boot, np.random.default_rng(seed))
    low, high = percentile_interval(means, confidence)
    point = array.mean(axis=0)
    if column:
        return float(point[0]), float(low[0]), float(high[0])
    return point, low, high


# --- rliable's aggregate and its stratified bootstrap -----------------------------------------


def iqm(scores) -> float:
    """Interquartile mean: the mean of the middle 50 % of all values (runs and tasks pooled).

    The same as scipy.stats.trim_mean(scores, 0.25, axis=None), which rliable's
    `aggregate_iqm` calls: sort, cut int(0.25 n) values off each end, average the rest.
    IQM of 1..8 is mean(3, 4, 5, 6) = 4.5.
    """
    ordered = np.sort(_as_1d(scores, "scores"))
    cut = int(0.25 * ordered.size)
    return float(ordered[cut:ordered.size - cut].mean())


def stratified_resample(scores: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """One stratified resample of (runs, tasks) scores: runs drawn with replacement, anew for
    each task, so every task keeps its number of runs (rliable's StratifiedBootstrap)."""
    runs, tasks = scores.shape
    picks = rng.integers(0, runs, size=(runs, tasks))
    return scores[picks, np.arange(tasks)]


def stratified_bootstrap_ci(scores, statistic: Callable = iqm, reps: int = 2000,
                            confidence: float = 0.95, seed: int = 0):
    """(point, low, high) of `statistic` over a (runs, tasks) array, stratified bootstrap.

    `statistic` maps a (runs, tasks) array to a number (default `iqm`); a vector counts as one
    task. The interval is the percentile interval of `reps` stratified resamples.
    """
    array = _as_runs_by_tasks(scores)
    rng = np.random.default_rng(seed)
    samples = np.array([statistic(stratified_resample(array, rng)) for _ in range(reps)])
    low, high = percentile_interval(samples, confidence)
    return float(statistic(array)), float(low), float(high)


def _paired(a, b, names: tuple[str, str], columns: str):
    """Both as (runs, columns) arrays, or ValueError if their columns (tasks, starts) differ."""
    a, b = _as_runs_by_tasks(a, names[0]), _as_runs_by_tasks(b, names[1])
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"{names[0]} and {names[1]} must hold the same {columns} (columns), got "
                         f"{a.shape[1]} and {b.shape[1]}.")
    return a, b


# --- probability of improvement ---------------------------------------------------------------


def improvement_probability(x, y) -> float:
    """Point estimate of P(X > Y): the mean over tasks of P(X > Y) + 0.5 P(X = Y).

    For each task this is the Mann-Whitney U statistic of x over y divided by n m: the
    fraction of all (x run, y run) pairs that x wins, a tie counting half. Identical samples
    give 0.5 and x always above y gives 1. `x` (runs_x, tasks), `y` (runs_y, tasks).
    """
    x, y = _paired(x, y, ("x", "y"), "tasks")
    # Every pair of runs, task by task: (runs_x, runs_y, tasks).
    wins = (x[:, None, :] > y[None, :, :]).mean(axis=(0, 1))
    ties = (x[:, None, :] == y[None, :, :]).mean(axis=(0, 1))
    return float(np.mean(wins + 0.5 * ties))


def probability_of_improvement(x, y, reps: int = 2000, confidence: float = 0.95,
                               seed: int = 0):
    """(point, low, high) of P(X > Y) (see `improvement_probability`), as rliable.

    The interval resamples x's runs and y's runs independently, within each task
    (rliable's StratifiedIndependentBootstrap), and takes percentiles.
    """
    x, y = _as_runs_by_tasks(x, "x"), _as_runs_by_tasks(y, "y")
    point = improvement_probability(x, y)
    rng = np.random.default_rng(seed)
    samples = np.array([improvement_probability(stratified_resample(x, rng),
                                                stratified_resample(y, rng))
                        for _ in range(reps)])
    low, high = percentile_interval(samples, confidence)
    return point, float(low), float(high)


def two_way_probability_of_improvement(a, b, reps: int = 2000, confidence: float = 0.95,
                                       seed: int = 0):
    """(point, low, high) of P(A > B) over the training seeds of two (runs, starts) arrays on
    the same starts: the point is `improvement_probability` of the per-run means over starts;
    each bootstrap draw resamples the starts once for both sides and the runs of each side
    independently, as `two_way_difference_ci` does. So a baseline (one run) still carries the
    start-to-start spread, which `probability_of_improvement` of per-run means cannot see."""
    a, b = _paired(a, b, ("a", "b"), "starts")
    point = improvement_probability(a.mean(axis=1)[:, None], b.mean(axis=1)[:, None])
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, a.shape[1], size=(reps, a.shape[1]))

    def resampled_run_means(scores):
        per_draw = scores[:, picks].mean(axis=2).T  # (reps, runs): each run over the drawn starts
        runs = rng.integers(0, scores.shape[0], size=per_draw.shape)
        return np.take_along_axis(per_draw, runs, axis=1)

    x, y = resampled_run_means(a), resampled_run_means(b)
    wins = (x[:, :, None] > y[:, None, :]).mean(axis=(1, 2))
    ties = (x[:, :, None] == y[:, None, :]).mean(axis=(1, 2))
    low, high = percentile_interval(wins + 0.5 * ties, confidence)
    return point, float(low), float(high)


# --- differences ------------------------------------------------------------------------------


def difference_ci(x, y, paired: bool = False, confidence: float = 0.95,
                  n_boot: int = DEFAULT_BOOT, seed: int = 0):
    """(mean(x) - mean(y), low, high) with a percentile bootstrap interval.

    paired=True: x[i] and y[i] belong together (the same start pose of the fixed start set),
    so the differences x - y are resampled; this removes the start-to-start spread and gives
    a narrower interval. paired=False: x and y are resampled independently (their lengths
    may differ).
    """
    x, y = _as_1d(x, "x"), _as_1d(y, "y")
    if paired:
        if x.size != y.size:
            raise ValueError(f"A paired difference needs as many x as y values, got {x.size} "
                             f"and {y.size}.")
        return mean_ci(x - y, confidence, n_boot, seed)
    rng = np.random.default_rng(seed)
    diffs = (_resample_means(x[:, None], n_boot, rng)
             - _resample_means(y[:, None], n_boot, rng))[:, 0]
    low, high = percentile_interval(diffs, confidence)
    return float(x.mean() - y.mean()), float(low), float(high)


MIN_PAIRED_SAMPLES = 10
"""The fewest paired samples (starts, or seeds when those are paired) a verdict is made from:
a percentile bootstrap over 3 differences excludes 0 whenever all three share a sign, which
happens 25 % of the time when there is no difference at all."""


def too_few(n: int) -> str | None:
    """"too few to decide (n = 3 paired samples; 10 needed)" when `n` < MIN_PAIRED_SAMPLES,
    else None; ValueError in one sentence if `n` is not a count >= 1."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a number of paired samples (an int >= 1), got {n!r}.")
    if n >= MIN_PAIRED_SAMPLES:
        return None
    return f"too few to decide (n = {int(n)} paired samples; {MIN_PAIRED_SAMPLES} needed)"


def decided(low: float, high: float, n: int | None = None) -> bool:
    """True if the interval [low, high] excludes 0: the sign of the difference is decided.

    `n`, the number of paired samples behind the interval, if given: never decided with fewer
    than MIN_PAIRED_SAMPLES (`too_few`). An interval that holds 0 is reported as "not
    decided", never as "no difference".
    """
    if n is not None and too_few(n):
        return False
    return bool(low > 0.0 or high < 0.0)


# --- seeds and starts together ------------------------------------------------------------------


def _two_way_means(scores: np.ndarray, start_picks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Means of resamples of a (runs, starts) array: runs drawn with replacement (anew in each
    resample), starts taken from `start_picks` (reps, starts), shared with the other side."""
    runs = scores.shape[0]
    run_picks = rng.integers(0, runs, size=(start_picks.shape[0], runs))
    # mean over picked runs and picked starts = mean over starts of the picked runs' column means
    per_start = np.stack([scores[r].mean(axis=0) for r in run_picks])  # (reps, starts)
    return np.take_along_axis(per_start, start_picks, axis=1).mean(axis=1)


def two_way_mean_ci(scores, confidence: float = 0.95, reps: int = 2000, seed: int = 0):
    """(mean, low, high) of a (runs, starts) array: a learned policy's training seeds (runs) by
    the fixed start set's poses (starts), e.g. explored m².

    Each bootstrap resample draws both seeds and starts with replacement, so the interval
    holds the spread between training runs and the spread between start poses. One run (a
    baseline that does not learn) makes it the plain bootstrap over starts.
    """
    array = _as_runs_by_tasks(scores)
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, array.shape[1], size=(reps, array.shape[1]))
    low, high = percentile_interval(_two_way_means(array, picks, rng), confidence)
    return float(array.mean()), float(low), float(high)


def _two_way_difference_draws(a, b, reps: int, seed: int):
    """(mean(a) - mean(b), the `reps` bootstrap draws of that difference): starts resampled
    once for both sides, the runs of each side independently."""
    a, b = _paired(a, b, ("a", "b"), "starts")
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, a.shape[1], size=(reps, a.shape[1]))
    diffs = _two_way_means(a, picks, rng) - _two_way_means(b, picks, rng)
    return float(a.mean() - b.mean()), diffs


def two_way_difference_ci(a, b, confidence: float = 0.95, reps: int = 2000, seed: int = 0):
    """(mean(a) - mean(b), low, high) for two (runs, starts) arrays on the same starts.

    The starts are resampled once for both sides (the comparison is paired by start pose),
    the runs of each side independently (different training seeds). Use it for a learned
    policy against another (10 seeds each) or against a baseline (one run).
    """
    diff, draws = _two_way_difference_draws(a, b, reps, seed)
    low, high = percentile_interval(draws, confidence)
    return diff, float(low), float(high)


def two_way_difference_test(a, b, confidence: float = 0.95, reps: int = 2000, seed: int = 0):
    """(difference, low, high, p): `two_way_difference_ci` (the same draws) and the two-sided
    p-value of "no difference" from the draws' standard error (`bootstrap_p_value`), which a
    family of comparisons can share out (`holm_adjusted`)."""
    diff, draws = _two_way_difference_draws(a, b, reps, seed)
    low, high = percentile_interval(draws, confidence)
    return diff, float(low), float(high), bootstrap_p_value(diff, draws)


# --- many comparisons at once ---------------------------------------------------------------------


def bootstrap_p_value(estimate: float, draws) -> float:
    """Two-sided p-value [0, 1] of "the true difference is 0" for an `estimate` whose
    bootstrap draws are `draws`: 2 P(Z > |estimate| / sd(draws)) for a standard normal Z (the
    bootstrap's standard error in a z-test). Smooth, so that it can be compared with levels
    far below 1 / len(draws), as a Holm correction over 26 comparisons needs (0.05 / 26)."""
    sd = float(np.std(np.asarray(draws, dtype=np.float64), ddof=1))
    if sd == 0.0:
        return 1.0 if estimate == 0.0 else 0.0
    return float(math.erfc(abs(estimate) / sd / math.sqrt(2.0)))


def holm_adjusted(p_values) -> np.ndarray:
    """Holm-Bonferroni adjusted p-values (Holm 1979), in the order given: sorted ascending,
    the k-th of m becomes max over j <= k of min(1, (m - j + 1) p_(j)). Deciding where the
    adjusted p-value is at most alpha keeps the chance of any false decision in the whole
    family at most alpha (family-wise error control), whatever the comparisons' dependence."""
    p = np.asarray(p_values, dtype=np.float64)
    m = p.size
    order = np.argsort(p, kind="stable")
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    adjusted = np.empty(m)
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted
