"""figures.coverage_curves and figures.explored_bars draw what they are given."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from explore_kit.show import figures  # noqa: E402


def synthetic_curves(seed, episodes=12, steps=60, rate=0.2):
    """Coverage curves (episodes, steps + 1) [m²]: non-decreasing, 0 at step 0."""
    rng = np.random.default_rng(seed)
    gains = rng.gamma(1.0, rate, size=(episodes, steps))
    return np.concatenate([np.zeros((episodes, 1)), np.cumsum(gains, axis=1)], axis=1)


def compare_rows():
    """compare.json-shaped rows for two maps."""
    def row(map_name, policy, mean, low, high):
        return {"map": map_name, "policy": policy, "episodes": 50, "steps_mean": 200.0,
                "collisions": 10, "explored_m2_mean": mean, "explored_m2_ci_low": low,
                "explored_m2_ci_high": high, "explored_frac_mean": mean / 85.8}
    return [row("map2", "random", 13.7, 12.0, 15.5), row("map2", "reflex", 30.1, 27.9, 32.0),
            row("map2", "curiosity", 41.0, 37.2, 44.9), row("map1", "random", 8.5, 7.0, 10.0)]


def test_coverage_curves_draw_a_mean_and_a_band_per_policy_and_the_bound():
    curves = {"random": synthetic_curves(0, rate=0.1), "curiosity": synthetic_curves(1)}
    fig = figures.coverage_curves(curves, bound_m2=85.8, title="test")
    ax = fig.axes[0]
    lines = ax.get_lines()
    assert len(lines) == 3 and len(ax.collections) == 2
    for line, (policy, data) in zip(lines, curves.items()):
        assert np.allclose(line.get_ydata(), data.mean(axis=0))
        assert line.get_label() == f"{policy} (n=12)"
    bound = lines[2]
    assert bound.get_linestyle() == "--" and np.allclose(bound.get_ydata(), 85.8)
    for band, data in zip(ax.collections, curves.values()):
        y = band.get_paths()[0].vertices[:, 1]
        assert y.min() >= data.min() - 1e-9 and y.max() <= data.max() + 1e-9
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0].startswith("random") and labels[2].startswith("bound: 85.8")
    assert ax.get_title() == "test" and ax.get_xlabel() == "step"
    plt.close(fig)


def test_coverage_curves_take_precomputed_bands_and_an_axis():
    mean = np.linspace(0, 10, 21)
    fig, ax = plt.subplots()
    out = figures.coverage_curves({"spin": (mean, mean - 1, mean + 1)}, ax=ax)
    assert out is fig and len(ax.get_lines()) == 1  # no bound given, no bound drawn
    band = ax.collections[0].get_paths()[0].vertices[:, 1]
    assert band.min() == pytest.approx(-1) and band.max() == pytest.approx(11)
    plt.close(fig)


def test_explored_bars_draw_one_bar_per_policy_of_the_map_with_its_interval():
    fig = figures.explored_bars(compare_rows(), "map2", bound_m2=85.8)
    ax = fig.axes[0]
    map2 = [r for r in compare_rows() if r["map"] == "map2"]
    assert len(ax.patches) == 3
    assert [p.get_height() for p in ax.patches] == [r["explored_m2_mean"] for r in map2]
    assert [t.get_text() for t in ax.get_xticklabels()] == [
        f"{r['policy']}\n(n=50)" for r in map2]
    # The error bars run from each row's ci_low to its ci_high.
    (segments,) = [c for c in ax.collections if hasattr(c, "get_segments")]
    ends = sorted((s[:, 1].min(), s[:, 1].max()) for s in segments.get_segments())
    assert ends == sorted((r["explored_m2_ci_low"], r["explored_m2_ci_high"]) for r in map2)
    (bound,) = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
    assert np.allclose(bound.get_ydata(), 85.8)
    plt.close(fig)


def test_explored_bars_refuse_a_map_without_rows():
    with pytest.raises(ValueError, match="map3"):
        figures.explored_bars(compare_rows(), "map3")
