"""intervals: known cases, the properties an interval must have, and agreement with rliable."""

import numpy as np
import pytest

from explore_kit.evaluate import intervals as iv


def gamma_scores(seed, shape, scale=5.0):
    """Skewed positive scores like explored areas [m²]."""
    return np.random.default_rng(seed).gamma(2.0, scale, size=shape)


# --- known cases ------------------------------------------------------------------------------


def test_iqm_of_one_to_eight_is_the_mean_of_three_to_six():
    assert iv.iqm(np.arange(1, 9)) == 4.5
    assert iv.iqm(np.arange(1, 9).reshape(4, 2)) == 4.5  # runs and tasks are pooled


def test_iqm_ignores_the_outer_quarters():
    assert iv.iqm([0, 1, 1, 1000]) == 1.0


def test_probability_of_improvement_known_cases():
    low, high = np.zeros((10, 2)), np.ones((12, 2))
    assert iv.improvement_probability(high, low) == 1.0
    assert iv.improvement_probability(low, high) == 0.0
    same = gamma_scores(0, (10, 3))
    assert iv.improvement_probability(same, same) == 0.5
    # Per task P(X > Y) + 0.5 P(X = Y), then the mean over tasks: 3/4 and 1/2 -> 5/8.
    x = np.array([[2.0, 1.0], [3.0, 1.0]])
    y = np.array([[1.0, 1.0], [2.5, 1.0]])
    assert iv.improvement_probability(x, y) == pytest.approx(0.625)


def test_probability_of_improvement_interval_of_separated_samples_is_one():
    assert iv.probability_of_improvement(np.full((8, 1), 5.0), np.zeros((9, 1)), reps=200) == (
        1.0, 1.0, 1.0)


def test_decided_means_the_interval_excludes_zero():
    assert iv.decided(0.1, 2.0) and iv.decided(-2.0, -0.1)
    assert not iv.decided(-0.1, 2.0) and not iv.decided(0.0, 1.0)


def test_three_paired_samples_of_one_sign_are_not_decided_and_ten_can_be():
    # Three differences of one sign: the bootstrap interval excludes 0 (every resample is
    # positive), which pure noise gives 2 * (1/2)**3 = 25 % of the time; the count refuses it.
    three = [0.4, 1.1, 2.0]
    _, low, high = iv.difference_ci(three, [0.0, 0.0, 0.0], paired=True)
    assert low > 0 and iv.decided(low, high)
    assert not iv.decided(low, high, n=3)
    assert iv.too_few(3) == "too few to decide (n = 3 paired samples; 10 needed)"
    assert iv.MIN_PAIRED_SAMPLES == 10
    ten = np.random.default_rng(0).normal(1.5, 0.5, size=10)
    _, low, high = iv.difference_ci(ten, np.zeros(10), paired=True)
    assert iv.too_few(10) is None and iv.decided(low, high, n=10)
    _, low, high = iv.difference_ci(ten - 1.5, np.zeros(10), paired=True)
    assert not iv.decided(low, high, n=10)   # enough samples, but the interval holds 0


@pytest.mark.parametrize("n", [0, -3, 2.5, True, "3"])
def test_too_few_refuses_a_count_that_is_not_one(n):
    with pytest.raises(ValueError, match="paired samples"):
        iv.too_few(n)


# --- properties of the intervals -------------------------------------------------------------


def test_mean_ci_contains_the_mean_and_narrows_with_more_data():
    few = gamma_scores(1, 10)
    many = gamma_scores(1, 400)
    mean, low, high = iv.mean_ci(few)
    assert low < mean < high and mean == pytest.approx(few.mean())
    _, low_many, high_many = iv.mean_ci(many)
    assert high_many - low_many < 0.5 * (high - low)


def test_mean_ci_is_deterministic_with_a_seed_and_varies_without_the_same_seed():
    values = gamma_scores(2, 30)
    assert iv.mean_ci(values, seed=3) == iv.mean_ci(values, seed=3)
    assert iv.mean_ci(values, seed=3) != iv.mean_ci(values, seed=4)


def test_mean_ci_of_curves_gives_one_interval_per_step_inside_the_data():
    curves = np.cumsum(gamma_scores(3, (20, 50), scale=0.1), axis=1)
    mean, low, high = iv.mean_ci(curves, n_boot=1000)
    assert mean.shape == low.shape == high.shape == (50,)
    assert np.all(low <= mean) and np.all(mean <= high)
    assert np.all(low >= curves.min(axis=0)) and np.all(high <= curves.max(axis=0))
    # Each column's interval is that column's own interval, rows resampled together.
    column = iv.mean_ci(curves[:, 10], n_boot=1000)
    assert column[1] == pytest.approx(low[10]) and column[2] == pytest.approx(high[10])


def test_mean_ci_of_one_value_is_that_value_and_bad_input_is_refused():
    assert iv.mean_ci([3.0]) == (3.0, 3.0, 3.0)
    with pytest.raises(ValueError, match="empty"):
        iv.mean_ci([])
    with pytest.raises(ValueError, match="NaN"):
        iv.mean_ci([1.0, np.nan])
    with pytest.raises(ValueError, match="confidence"):
        iv.mean_ci([1.0, 2.0], confidence=95)


def test_stratified_bootstrap_contains_the_point_narrows_and_is_deterministic():
    few, many = gamma_scores(4, (10, 3)), gamma_scores(4, (200, 3))
    point, low, high = iv.stratified_bootstrap_ci(few, reps=500)
    assert low < point < high
    _, low_many, high_many = iv.stratified_bootstrap_ci(many, reps=500)
    assert high_many - low_many < 0.5 * (high - low)
    assert iv.stratified_bootstrap_ci(few, reps=500, seed=7) == iv.stratified_bootstrap_ci(
        few, reps=500, seed=7)


def test_stratified_resample_keeps_every_task_in_its_column():
    scores = np.array([[1.0, 10.0], [2.0, 20.0], [3.0, 30.0]])
    resample = iv.stratified_resample(scores, np.random.default_rng(0))
    assert set(resample[:, 0]) <= {1.0, 2.0, 3.0} and set(resample[:, 1]) <= {10.0, 20.0, 30.0}


def test_difference_ci_paired_is_narrower_when_starts_matter():
    rng = np.random.default_rng(5)
    start_effect = rng.gamma(2.0, 10.0, size=50)  # some starts are easy for every policy
    x = start_effect + 2.0 + rng.normal(0, 0.5, 50)
    y = start_effect + rng.normal(0, 0.5, 50)
    diff, low, high = iv.difference_ci(x, y, paired=True)
    diff_u, low_u, high_u = iv.difference_ci(x, y, paired=False)
    assert diff == pytest.approx(diff_u) == pytest.approx(x.mean() - y.mean())
    assert low < diff < high and low_u < diff_u < high_u
    assert iv.decided(low, high) and not iv.decided(low_u, high_u)
    assert high - low < 0.2 * (high_u - low_u)
    with pytest.raises(ValueError, match="paired"):
        iv.difference_ci(x, y[:10], paired=True)


# --- agreement with rliable ------------------------------------------------------------------
# Tolerance: the two bootstraps draw different resamples, so their interval ends differ by
# Monte Carlo noise only. With the reps below that noise is about 1 % of the interval's
# width; the tests allow each end to differ by 5 % of the point estimate (IQM) or by
# 0.02 (probability of improvement, a number in [0, 1]).


def test_iqm_and_its_stratified_interval_match_rliable():
    rly = pytest.importorskip("rliable.library")
    metrics = pytest.importorskip("rliable.metrics")
    scores = gamma_scores(6, (30, 3))
    assert iv.iqm(scores) == pytest.approx(metrics.aggregate_iqm(scores), rel=1e-12)
    point, low, high = iv.stratified_bootstrap_ci(scores, iv.iqm, reps=5000)
    np.random.seed(0)  # rliable's StratifiedBootstrap draws from numpy's global state
    points, intervals = rly.get_interval_estimates(
        {"x": scores}, lambda s: np.array([metrics.aggregate_iqm(s)]), reps=5000)
    assert point == pytest.approx(points["x"][0], rel=1e-12)
    assert low == pytest.approx(intervals["x"][0, 0], rel=0.05)
    assert high == pytest.approx(intervals["x"][1, 0], rel=0.05)


def test_probability_of_improvement_and_its_interval_match_rliable():
    rly = pytest.importorskip("rliable.library")
    metrics = pytest.importorskip("rliable.metrics")
    x, y = gamma_scores(7, (20, 2)), gamma_scores(8, (15, 2), scale=4.0)
    y[:3, 1] = x[:3, 1]  # some ties
    assert iv.improvement_probability(x, y) == pytest.approx(
        metrics.probability_of_improvement(x, y), abs=1e-12)
    point, low, high = iv.probability_of_improvement(x, y, reps=2000)
    np.random.seed(0)
    points, intervals = rly.get_interval_estimates(
        {"x": [x, y]}, lambda a, b: np.array([metrics.probability_of_improvement(a, b)]),
        reps=2000)
    assert point == pytest.approx(points["x"][0], abs=1e-12)
    assert low == pytest.approx(intervals["x"][0, 0], abs=0.02)
    assert high == pytest.approx(intervals["x"][1, 0], abs=0.02)


def test_mean_ci_matches_scipy_percentile_bootstrap():
    stats = pytest.importorskip("scipy.stats")
    values = gamma_scores(9, 50)
    _, low, high = iv.mean_ci(values, n_boot=5000)
    ref = stats.bootstrap((values,), np.mean, n_resamples=5000, method="percentile",
                          random_state=0).confidence_interval
    assert low == pytest.approx(ref.low, rel=0.05) and high == pytest.approx(ref.high, rel=0.05)


def test_two_way_interval_holds_seed_spread_and_reduces_to_starts_for_one_run():
    from explore_kit.evaluate.intervals import mean_ci, two_way_difference_ci, two_way_mean_ci

    rng = np.random.default_rng(3)
    starts = rng.normal(20, 5, size=50)
    # Ten seeds whose means differ a lot: the interval must be wider than the starts-only one.
    seeds = rng.normal(0, 6, size=(10, 1))
    scores = starts[None, :] + seeds
    _, low, high = two_way_mean_ci(scores)
    _, low_1, high_1 = two_way_mean_ci(scores[:1])
    assert high - low > 1.5 * (high_1 - low_1)
    # One run: the same as a bootstrap over starts (within resampling noise).
    _, lo_b, hi_b = mean_ci(scores[0])
    assert abs((high_1 - low_1) - (hi_b - lo_b)) < 0.25 * (hi_b - lo_b)
    # A policy 3 m² better at every start, over the same starts, is decided; itself is not.
    diff, lo, hi = two_way_difference_ci(scores[:1] + 3.0, scores[:1])
    assert diff == pytest.approx(3.0) and lo == pytest.approx(3.0) and hi == pytest.approx(3.0)
    diff, lo, hi = two_way_difference_ci(scores, scores)
    assert diff == 0.0 and lo < 0 < hi
    with pytest.raises(ValueError, match="same starts"):
        two_way_difference_ci(scores, scores[:, :10])


def test_holm_adjusted_p_values_by_hand_and_the_family_wise_error_it_keeps():
    # Sorted 0.005, 0.01, 0.03, 0.04: times 4, 3, 2, 1 -> 0.02, 0.03, 0.06, 0.04 -> running max.
    assert np.allclose(iv.holm_adjusted([0.01, 0.04, 0.03, 0.005]), [0.03, 0.06, 0.06, 0.02])
    assert np.allclose(iv.holm_adjusted([0.9, 0.8]), [1.0, 1.0])
    # 26 comparisons of pure noise, 400 times: the chance of any p <= 0.05 unadjusted is about
    # 1 - 0.95**26 = 74 %, after Holm about 5 % at most.
    rng = np.random.default_rng(0)
    p = rng.uniform(size=(400, 26))
    assert (p <= 0.05).any(axis=1).mean() > 0.6
    assert np.mean([(iv.holm_adjusted(row) <= 0.05).any() for row in p]) <= 0.08


def test_bootstrap_p_value_follows_the_draws_standard_error():
    draws = np.random.default_rng(1).normal(2.0, 1.0, 20000)
    assert iv.bootstrap_p_value(2.0, draws) == pytest.approx(0.0455, abs=0.002)  # z = 2
    assert iv.bootstrap_p_value(0.0, draws) == pytest.approx(1.0)
    a = np.random.default_rng(2).normal(10, 2, (3, 40))
    diff, low, high, p = iv.two_way_difference_test(a + 1.0, a)
    assert (diff, low, high) == iv.two_way_difference_ci(a + 1.0, a) and p < 1e-4


def test_probability_of_improvement_over_a_baseline_carries_the_start_spread():
    rng = np.random.default_rng(3)
    learned = rng.normal(10.5, 5.0, (10, 50))  # 10 seeds x 50 starts, each episode its own luck
    baseline = rng.normal(10.0, 5.0, (1, 50))  # one run on the same starts
    point, low, high = iv.two_way_probability_of_improvement(learned, baseline)
    assert point == iv.improvement_probability(learned.mean(1)[:, None], baseline.mean(1)[:, None])
    # Over seeds alone the baseline is one fixed number; over starts too its mean moves.
    _, old_low, old_high = iv.probability_of_improvement(learned.mean(1), baseline.mean(1))
    assert low <= point <= high and high - low > old_high - old_low + 0.1, (low, high, old_low, old_high)
    far = iv.two_way_probability_of_improvement(learned + 100.0, baseline)
    assert far == (1.0, 1.0, 1.0)
