import matplotlib

matplotlib.use("Agg")

from explore_kit.config import EnvConfig
from explore_kit.world.env import ExploreEnv
from conftest import square_room
from explore_kit.show.widgets import draw_frame, drive_by_hand, record_episode, replay


def test_drive_by_hand_steps_the_robot_and_stops_at_a_collision():
    box = drive_by_hand(square_room(inner_cells=12, start=(2.0, 1.75, 0.0)))
    env = box.env
    start = env.pose
    box.press(0)
    assert env.steps == 1 and env.pose[0] > start[0]  # facing east
    for _ in range(60):
        box.press(0)
    assert env.collided
    steps = env.steps
    box.press(0)
    assert env.steps == steps  # no stepping after the episode ended


def test_record_and_replay_an_episode():
    env = ExploreEnv("map2", EnvConfig(max_steps=50))
    frames = record_episode(env, lambda obs: 1, seed=0)
    assert len(frames) == env.config.max_steps + 1  # spinning in place never collides
    assert frames[-1].coverage_m2 >= frames[0].coverage_m2
    widget = replay(env.map, frames)
    slider = widget.children[0]
    assert slider.max == len(frames) - 1
    slider.value = 10
    fig = draw_frame(env.map, frames[10])
    assert len(fig.axes) == 2
