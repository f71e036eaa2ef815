"""One function per figure of the paper, each returning a matplotlib Figure.

Fig. 1 and 3 draw the maps, Fig. 2 and 4 the diagrams, Fig. 5 to 7 the curves from the
per-episode logs that `train` and `evaluate` write. Curves are means over seeds with the
spread (min to max over seeds) shaded, smoothed by a moving average of `window` episodes.
`coverage_curves` and `explored_bars` draw the evaluation: explored area [m²] with its
bootstrap interval (`intervals`) beside the coverage bound (`reachable.coverage_bound`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from explore_kit.evaluate.intervals import mean_ci
from explore_kit.store.layout import selection_results_file
from explore_kit.store.logs import read_log
from explore_kit.store.run_folder import LOG_FILE, run_name, run_seed
from explore_kit.world.maps import OccupancyMap, load_map

# The paper's colours: blue for curiosity, orange for extrinsic.
COLORS = {"curiosity": "tab:blue", "extrinsic": "tab:orange"}
LABELS = {"curiosity": "DDQN with $R^{intrinsic}$", "extrinsic": "DDQN with $R^{extrinsic}$ only"}


def smooth(values, window: int) -> np.ndarray:
    """Moving average over the last `window` values (shorter at the start), same length."""
    values = np.asarray(values, dtype=float)
    if window <= 1 or len(values) == 0:
        return values
    cumsum = np.cumsum(np.insert(values, 0, 0.0))
    idx = np.arange(1, len(values) + 1)
    lo = np.maximum(0, idx - window)
    return (cumsum[idx] - cumsum[lo]) / (idx - lo)


def _band(ax, runs: list, key: str, color: str, label: str, window: int) -> None:
    """Mean over runs of `key` per episode, with the min-max band over runs."""
    n = min(len(r) for r in runs)
    curves = np.array([smooth([row[key] for row in r[:n]], window) for r in runs])
    x = np.arange(n)
    ax.plot(x, curves.mean(axis=0), color=color, label=f"{label} (n={len(runs)})")
    if len(runs) > 1:
        ax.fill_between(x, curves.min(axis=0), curves.max(axis=0), color=color, alpha=0.2, lw=0)


def draw_map(occ_map: OccupancyMap, ax=None, title: str | None = None, explored=None,
             trajectory=None):
    """The occupancy grid in metres (walls dark), optionally explored cells and a path."""
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 5))
    width, height = occ_map.size_m
    x0, y0 = occ_map.origin_m
    image = np.where(occ_map.occupied, 0.15, 1.0)
    if explored is not None:
        image = np.where(explored & ~occ_map.occupied, 0.8, image)
    ax.imshow(image, cmap="gray", vmin=0, vmax=1, extent=(x0, x0 + width, y0, y0 + height),
              interpolation="nearest")
    if trajectory is not None and len(trajectory):
        path = np.asarray(trajectory)
        ax.plot(path[:, 0], path[:, 1], color="tab:red", lw=1.5)
    if occ_map.start is not None:
        x, y, heading = occ_map.start
        ax.annotate("", xy=(x + 0.6 * np.cos(heading), y + 0.6 * np.sin(heading)), xytext=(x, y),
                    arrowprops=dict(arrowstyle="->", color="tab:green", lw=2))
        ax.plot(x, y, "o", color="tab:green")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or occ_map.name)
    ax.set_aspect("equal")
    return ax


def map_figure(map_name, title: str):
    """One map drawn alone (walls, free cells, start pose in green), 6 x 5 inches."""
    fig, ax = plt.subplots(figsize=(6, 5))
    draw_map(load_map(map_name), ax, title)
    fig.tight_layout()
    return fig


def fig1(map_name="map1"):
    """Fig. 1: Map-1, the training map (start pose in green)."""
    return map_figure(map_name, "Fig. 1: Map-1 (training)")


def fig3(map_name="map2"):
    """Fig. 3: Map-2, the test map."""
    return map_figure(map_name, "Fig. 3: Map-2 (test)")


def _box(ax, xy, text, width=0.28, height=0.16, color="#dde8f5"):
    x, y = xy
    ax.add_patch(plt.Rectangle((x - width / 2, y - height / 2), width, height, fc=color, ec="k"))
    ax.text(x, y, text, ha="center", va="center", fontsize=10)


def _arrow(ax, start, end, text="", offset=(0, 0.04)):
    ax.annotate("", xy=end, xytext=start, arrowprops=dict(arrowstyle="->", lw=1.5))
    if text:
        mid = ((start[0] + end[0]) / 2 + offset[0], (start[1] + end[1]) / 2 + offset[1])
        ax.text(*mid, text, ha="center", fontsize=9)


def fig2():
    """Fig. 2: the agent-environment loop (S_t, A_t, R_t+1, S_t+1)."""
    fig, ax = plt.subplots(figsize=(6, 3.2))
    _box(ax, (0.5, 0.8), "Agent (Double DQN)", width=0.56, height=0.2)
    _box(ax, (0.5, 0.2), "Environment\n(robot, LiDAR, map)", width=0.56, height=0.24, color="#f5e6d3")
    for start, end in [((0.78, 0.8), (0.95, 0.8)), ((0.95, 0.8), (0.95, 0.2)), ((0.95, 0.2), (0.78, 0.2)),
                       ((0.22, 0.2), (0.05, 0.2)), ((0.05, 0.2), (0.05, 0.8)), ((0.05, 0.8), (0.22, 0.8))]:
        _arrow(ax, start, end)
    ax.text(0.98, 0.5, "action $A_t$", va="center", ha="left", fontsize=10)
    ax.text(0.02, 0.5, "state $S_{t+1}$\n(200 ranges)\nreward $R_{t+1}$", va="center",
            ha="right", fontsize=10)
    ax.set_xlim(-0.35, 1.25)
    ax.set_ylim(0, 1)
    ax.axis("off")
    ax.set_title("Fig. 2: agent-environment interaction")
    return fig


def fig4():
    """Fig. 4: the forward model of the ICM: (S_t, A_t) -> S'_t+1, error -> R_intrinsic."""
    fig, ax = plt.subplots(figsize=(7, 3))
    _box(ax, (0.1, 0.75), "$S_t$\n200 ranges", width=0.16)
    _box(ax, (0.1, 0.3), "$A_t$\naction", width=0.16)
    _box(ax, (0.42, 0.52), "forward model\n201-64-64-200", width=0.24, color="#e3f0dc")
    _box(ax, (0.72, 0.52), "$S'_{t+1}$", width=0.12)
    _box(ax, (0.72, 0.15), "$S_{t+1}$", width=0.12)
    _box(ax, (0.92, 0.33), "$R^{intrinsic}$\n(Eq. 9)", width=0.14, color="#f5e6d3")
    _arrow(ax, (0.18, 0.72), (0.30, 0.57))
    _arrow(ax, (0.18, 0.33), (0.30, 0.47))
    _arrow(ax, (0.54, 0.52), (0.66, 0.52))
    _arrow(ax, (0.78, 0.48), (0.88, 0.40))
    _arrow(ax, (0.78, 0.19), (0.88, 0.27))
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.axis("off")
    ax.set_title("Fig. 4: intrinsic curiosity module (forward model)")
    return fig


def fig5(curiosity_runs: list, window: int = 20):
    """Fig. 5: training curiosity reward R_intrinsic per episode on Map-1 (mean per step)."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    _band(ax, curiosity_runs, "mean_intrinsic", COLORS["curiosity"], LABELS["curiosity"], window)
    ax.set_xlabel("training episode")
    ax.set_ylabel("$R^{intrinsic}$ per step (Eq. 9)")
    ax.set_title(f"Fig. 5: curiosity reward during training on Map-1 ({window}-episode mean)")
    ax.legend()
    fig.tight_layout()
    return fig


def fig6(runs_by_reward: dict, window: int = 20):
    """Fig. 6: training episode steps on Map-1, curiosity (blue) and extrinsic (orange)."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for reward in ("curiosity", "extrinsic"):
        if runs_by_reward.get(reward):
            _band(ax, runs_by_reward[reward], "steps", COLORS[reward], LABELS[reward], window)
    ax.set_xlabel("training episode")
    ax.set_ylabel("episode steps")
    ax.set_title(f"Fig. 6: training episode steps on Map-1 ({window}-episode mean)")
    ax.legend()
    fig.tight_layout()
    return fig


def fig7(test_rows_by_reward: dict):
    """Fig. 7: test episode steps on Map-2, start by start of the fixed set: the mean over
    seeds of each reward's paper-picked policy, with the range over seeds shaded."""
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for reward in ("curiosity", "extrinsic"):
        runs = test_rows_by_reward.get(reward, [])
        if not runs:
            continue
        steps = np.array([[r["steps"] for r in rows] for rows in runs], dtype=float)
        x = np.arange(steps.shape[1])
        ax.plot(x, steps.mean(axis=0), "o-", ms=3, color=COLORS[reward],
                label=f"$\\pi_{{{reward}}}$ (mean of {len(runs)} seeds)")
        ax.fill_between(x, steps.min(axis=0), steps.max(axis=0), color=COLORS[reward], alpha=0.15)
    ax.set_xlabel("test episode (start pose of the fixed Map-2 set)")
    ax.set_ylabel("episode steps")
    ax.set_title("Fig. 7: test episodes on Map-2 (shaded: range over seeds)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    fig.tight_layout()
    return fig


def load_reproduction(out_dir) -> tuple[dict, dict]:
    """(training logs, test logs) by reward, each a list over seeds, from a reproduce folder."""
    out = Path(out_dir)
    train_runs, test_runs = {}, {}
    for reward in ("curiosity", "extrinsic"):
        folders = sorted(out.glob(run_name(reward, "*")), key=run_seed)
        train_runs[reward] = [read_log(f / LOG_FILE) for f in folders if (f / LOG_FILE).exists()]
        # Fig. 7 follows the paper: the longest training episode's weights on Map-2.
        tests = [selection_results_file(f, "paper", "map2") for f in folders]
        test_runs[reward] = [read_log(t) for t in tests if t.exists()]
    return train_runs, test_runs


def save_all(out_dir, figure_dir=None, window: int = 20) -> list[Path]:
    """Write fig1.png to fig7.png for a reproduce folder; returns the paths."""
    train_runs, test_runs = load_reproduction(out_dir)
    target = Path(figure_dir or out_dir)
    target.mkdir(parents=True, exist_ok=True)
    figures = {
        "fig1": fig1(), "fig2": fig2(), "fig3": fig3(), "fig4": fig4(),
        "fig5": fig5(train_runs["curiosity"], window),
        "fig6": fig6(train_runs, window), "fig7": fig7(test_runs),
    }
    paths = []
    for name, fig in figures.items():
        path = target / f"{name}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths


# --- evaluation figures: explored area with intervals and the coverage bound ----------------


def _policy_color(policy: str, index: int) -> str:
    """The paper's colour for a learned policy named after its reward, else the default cycle."""
    for reward, color in COLORS.items():
        if reward in policy:
            return color
    return f"C{(index + 2) % 10}"  # C0 and C1 are the two learned policies' blue and orange


def _bound_line(ax, bound_m2: float | None) -> None:
    """A dashed horizontal line at the coverage bound [m²] (see reachable.coverage_bound)."""
    if bound_m2 is not None:
        ax.axhline(bound_m2, color="0.3", ls="--", lw=1.2,
                   label=f"bound: {bound_m2:.1f} m² visible from reachable cells")


def coverage_curves(curves_by_policy: dict, bound_m2: float | None = None, title=None, ax=None,
                    confidence: float = 0.95, n_boot: int = 2000, seed: int = 0):
    """Mean explored area [m²] against episode step, one line per policy with its interval band.

    `curves_by_policy` maps a policy name to its coverage curves, an array (episodes,
    steps + 1) of explored m² after each step (`EpisodeResult.curve_m2`, stacked); the band
    is the `confidence` percentile bootstrap interval over episodes (`intervals.mean_ci`).
    A value may instead be a precomputed (mean, low, high) triple of (steps + 1,) arrays.
    `bound_m2` draws the coverage bound as a dashed line. Returns the Figure.
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 3.8))
    for i, (policy, curves) in enumerate(curves_by_policy.items()):
        if isinstance(curves, tuple):
            mean, low, high = (np.asarray(c, dtype=float) for c in curves)
            label = policy
        else:
            curves = np.atleast_2d(np.asarray(curves, dtype=float))
            mean, low, high = mean_ci(curves, confidence, n_boot, seed)
            label = f"{policy} (n={len(curves)})"
        steps = np.arange(len(mean))
        color = _policy_color(policy, i)
        ax.plot(steps, mean, color=color, label=label)
        ax.fill_between(steps, low, high, color=color, alpha=0.2, lw=0)
    _bound_line(ax, bound_m2)
    ax.set_xlabel("step")
    ax.set_ylabel("explored area [m²]")
    ax.set_ylim(bottom=0)
    ax.set_title(title or f"Explored area, mean with {confidence:.0%} interval over episodes")
    ax.legend(loc="best", fontsize=8)
    ax.figure.tight_layout()
    return ax.figure


def explored_bars(rows: list, map_name: str, bound_m2: float | None = None, ax=None):
    """Mean explored area [m²] per policy on one map, a bar each with its interval as error bar.

    `rows` are compare.json rows: {"map", "policy", "episodes", "explored_m2_mean",
    "explored_m2_ci_low", "explored_m2_ci_high", ...}; only those of `map_name` are drawn, in
    their order. `bound_m2` draws the coverage bound as a dashed line. Returns the Figure.
    """
    mine = [r for r in rows if r["map"] == map_name]
    if not mine:
        raise ValueError(f"No rows for map '{map_name}': the rows hold "
                         f"{sorted({r['map'] for r in rows})}.")
    if ax is None:
        _, ax = plt.subplots(figsize=(1.2 * len(mine) + 2.5, 3.8))
    means = np.array([r["explored_m2_mean"] for r in mine])
    errors = np.array([[m - r["explored_m2_ci_low"] for m, r in zip(means, mine)],
                       [r["explored_m2_ci_high"] - m for m, r in zip(means, mine)]])
    x = np.arange(len(mine))
    ax.bar(x, means, yerr=errors, capsize=4,
           color=[_policy_color(r["policy"], i) for i, r in enumerate(mine)])
    ax.set_xticks(x, [f"{r['policy']}\n(n={r['episodes']})" for r in mine])
    _bound_line(ax, bound_m2)
    ax.set_ylabel("explored area [m²]")
    ax.set_title(f"Explored area on {map_name}: mean and interval over episodes")
    if bound_m2 is not None:
        top = max(bound_m2, float(np.max(means + errors[1])))
        ax.set_ylim(0, 1.15 * top)  # room for the legend above the bound line
        ax.legend(loc="upper left", fontsize=8)
    ax.figure.tight_layout()
    return ax.figure
