"""ipywidgets for the notebooks: drive the robot by hand, replay an episode with a slider.

Both draw with matplotlib: the map with explored cells, the robot and its scan on the left,
the 200 ranges the network sees on the right.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import ipywidgets as W
import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display

from explore_kit.world.env import ExploreEnv
from explore_kit.show.figures import draw_map
from explore_kit.world.sim import ACTION_NAMES


@dataclass
class Frame:
    """One step of an episode: what the robot saw and where it was."""

    step: int
    pose: tuple[float, float, float]
    ranges: np.ndarray
    scan_xy: np.ndarray
    explored: np.ndarray
    coverage_m2: float
    reward: float


def snapshot(env: ExploreEnv, reward: float = 0.0) -> Frame:
    """The env's current step as a Frame (copies, so later steps do not change it)."""
    return Frame(env.steps, env.pose, env.ranges.copy(), env.scan_points(),
                 env.coverage.explored.copy(), env.coverage.area_m2, reward)


def record_episode(env: ExploreEnv, act, seed: int | None = None, pose=None) -> list[Frame]:
    """Play one episode with `act(obs) -> action` and keep every step as a Frame.

    `pose` (x [m], y [m], heading [rad]), e.g. a row of a fixed start set, sets the start;
    else the env draws one from `seed`."""
    options = None if pose is None else {"pose": tuple(float(v) for v in pose)}
    obs, _ = env.reset(seed=seed, options=options)
    frames = [snapshot(env)]
    while True:
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        frames.append(snapshot(env, reward))
        if terminated or truncated:
            return frames


def draw_frame(env_map, frame: Frame, trajectory=None, fig=None):
    """Map view and range plot of one Frame; returns the Figure."""
    if fig is None:
        fig = plt.figure(figsize=(10, 4))
    fig.clear()
    ax_map, ax_scan = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.3, 1]})
    draw_map(env_map, ax_map, explored=frame.explored, trajectory=trajectory)
    if len(frame.scan_xy):
        ax_map.plot(frame.scan_xy[:, 0], frame.scan_xy[:, 1], ".", color="tab:red", ms=2)
    x, y, heading = frame.pose
    ax_map.plot(x, y, "o", color="tab:green", ms=8)
    ax_map.arrow(x, y, 0.4 * np.cos(heading), 0.4 * np.sin(heading), width=0.04, color="k")
    ax_map.set_title(f"step {frame.step}: explored {frame.coverage_m2:.1f} m²")
    ax_scan.plot(frame.ranges, color="tab:red")
    ax_scan.set_ylim(0, 1.05)
    ax_scan.set_xlabel("beam (0 = right, 199 = left)")
    ax_scan.set_ylabel("range / max range (the state $S_t$)")
    ax_scan.set_title(f"reward {frame.reward:g}")
    fig.tight_layout()
    return fig


def drive_by_hand(map_name="map1", config=None, seed: int = 0):
    """Three buttons (forward, left, right) and a reset: drive the robot, watch scan and
    explored area. Returns the widget (display it, or let the cell show it)."""
    env = ExploreEnv(map_name, config)
    env.reset(seed=seed)
    path = [env.pose[:2]]
    output = W.Output()
    status = W.HTML()
    frame = [snapshot(env)]

    def redraw():
        with output:
            output.clear_output(wait=True)
            fig = draw_frame(env.map, frame[0], trajectory=path)
            display(fig)
            plt.close(fig)
        status.value = (f"<b>step {env.steps}</b> &nbsp; explored {env.coverage.area_m2:.1f} m² "
                        f"({100 * env.coverage.fraction:.1f} %)"
                        + (" &nbsp; <b style='color:red'>collided: reward -100, episode over</b>"
                           if env.collided else ""))

    def on_action(action):
        def handler(_):
            if env.collided or env.steps >= env.config.max_steps:
                return
            _, reward, *_ = env.step(action)
            path.append(env.pose[:2])
            frame[0] = snapshot(env, reward)
            redraw()
        return handler

    def on_reset(_):
        env.reset()
        path[:] = [env.pose[:2]]
        frame[0] = snapshot(env)
        redraw()

    buttons = []
    for action, name in enumerate(ACTION_NAMES):
        button = W.Button(description=f"{action}: {name}")
        button.on_click(on_action(action))
        buttons.append(button)
    reset = W.Button(description="reset", button_style="warning")
    reset.on_click(on_reset)
    redraw()
    box = W.VBox([W.HBox(buttons + [reset]), status, output])
    box.env = env  # for tests and for students who want to step it from code
    box.press = lambda action: on_action(action)(None)
    return box


def replay(env_map, frames: list[Frame]):
    """A slider over the steps of a recorded episode."""
    output = W.Output()
    path = np.array([f.pose[:2] for f in frames])
    slider = W.IntSlider(value=0, min=0, max=len(frames) - 1, description="step",
                         continuous_update=False)

    def show(change=None):
        with output:
            output.clear_output(wait=True)
            fig = draw_frame(env_map, frames[slider.value], trajectory=path[: slider.value + 1])
            display(fig)
            plt.close(fig)

    slider.observe(show, names="value")
    show()
    return W.VBox([slider, output])


@functools.lru_cache(maxsize=4)
def shared_drive_by_hand(map_name: str = "map1"):
    """`drive_by_hand(map_name)`, made once per map per kernel: notebook 01's section 6 shows it,
    and its exercises read the same widget's env, whichever section ran first."""
    return drive_by_hand(map_name)
