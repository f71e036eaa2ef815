"""explore-kit snapshot: one episode of a recording drawn as a PNG (or GIF) from the .rrd alone."""

import numpy as np
import pytest
from PIL import Image

import explore_kit
from explore_kit.cli import main
from explore_kit.show.recording import Recorder
from explore_kit.show.recording.entities import root_color
from explore_kit.show.snapshot import SnapshotError, read_episode, snapshot

ROOTS = ("curiosity", "extrinsic")


def drive(recorder, env, root, *, episodes=2, max_steps=25, seed=0):
    """Random actions, every step logged as train.run_episode does (as in test_recording)."""
    rng = np.random.default_rng(seed)
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        recorder.log_step(episode=episode, step=0, pose=env.pose, ranges=env.ranges,
                          scan_xy=env.scan_points(), explored=env.coverage.explored,
                          reward_extrinsic=0.0, reward_intrinsic=0.0, root=root)
        for _ in range(max_steps):
            _, reward, terminated, truncated, info = env.step(int(rng.choice(3, p=[0.6, 0.2, 0.2])))
            recorder.log_step(episode=episode, step=info["step"], pose=env.pose, ranges=env.ranges,
                              scan_xy=env.scan_points(), explored=env.coverage.explored,
                              reward_extrinsic=reward, reward_intrinsic=0.0, root=root)
            if terminated or truncated:
                break
        recorder.log_episode({"episode": episode, "steps": info["step"],
                              "coverage_m2": info["coverage_m2"]}, root=root)


@pytest.fixture(scope="module")
def rrd(tmp_path_factory):
    """A tiny recording on Map-2: two roots, two short random episodes each."""
    path = tmp_path_factory.mktemp("snap") / "two.rrd"
    env = explore_kit.ExploreEnv("map2")
    try:
        with Recorder(path, properties={"map": "map2"}) as recorder:
            for i, root in enumerate(ROOTS):
                recorder.log_map(env.map, root=root)
                drive(recorder, env, root, seed=10 * i)
    finally:
        env.close()
    return path


def color_pixels(png, rgb, tol=12) -> int:
    pixels = np.asarray(Image.open(png).convert("RGB")).astype(int)
    return int((np.abs(pixels - np.array(rgb)).max(axis=-1) <= tol).sum())


def test_episode_is_read_back_with_its_map_path_and_explored_cells(rrd):
    grids, tracks = read_episode(rrd, episode=1)
    assert tuple(tracks) == ROOTS
    for root in ROOTS:
        track, grid = tracks[root], grids[root]
        assert track.episode == 1 and track.steps[0] == 0
        assert list(track.steps) == sorted(track.steps)
        assert track.poses.shape == (len(track.steps), 3)
        e = grid.extent
        assert (e.x_m <= track.poses[:, 0]).all() and (track.poses[:, 0] <= e.x_m + e.width_m).all()
        assert grid.occupied.any() and not grid.occupied.all()
        final = track.explored_at(int(track.steps[-1]))
        assert final.shape == grid.occupied.shape and final.any()
        # The recorded explored area is what the grid's cells add up to.
        assert final.sum() * grid.cell_m ** 2 == pytest.approx(track.explored_m2)


def test_png_shows_every_root_in_its_colour(rrd, tmp_path):
    out = snapshot(rrd, tmp_path / "snap.png", episode=0)
    width, height = Image.open(out).size
    assert 600 <= width <= 2000 and 300 <= height <= 1200 and width > height
    for root in ROOTS:
        assert color_pixels(out, root_color(root)) > 200, root


def test_one_root_draws_one_panel(rrd, tmp_path):
    both = Image.open(snapshot(rrd, tmp_path / "both.png")).size
    one = snapshot(rrd, tmp_path / "one.png", roots=["extrinsic"])
    assert Image.open(one).size[0] < both[0]
    assert color_pixels(one, root_color("extrinsic")) > 200
    assert color_pixels(one, root_color("curiosity")) == 0


def test_gif_has_frames_over_the_steps(rrd, tmp_path):
    out = snapshot(rrd, tmp_path / "snap.gif", frames=4)
    with Image.open(out) as gif:
        assert gif.n_frames == 4


def test_cli_writes_the_picture(rrd, tmp_path, capsys):
    out = tmp_path / "cli.png"
    assert main(["snapshot", str(rrd), "--out", str(out), "--episode", "1"]) == 0
    assert out.stat().st_size > 10_000 and "wrote" in capsys.readouterr().out


@pytest.mark.parametrize("case", ["missing", "not_rrd", "episode", "root", "suffix"])
def test_bad_input_is_one_sentence_and_exit_2(rrd, tmp_path, capsys, case):
    bad = tmp_path / "bad.rrd"
    bad.write_text("not a recording")
    argv = {"missing": [str(tmp_path / "nope.rrd"), "--out", str(tmp_path / "x.png")],
            "not_rrd": [str(bad), "--out", str(tmp_path / "x.png")],
            "episode": [str(rrd), "--out", str(tmp_path / "x.png"), "--episode", "7"],
            "root": [str(rrd), "--out", str(tmp_path / "x.png"), "--roots", "spin"],
            "suffix": [str(rrd), "--out", str(tmp_path / "x.jpg")]}[case]
    assert main(["snapshot", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("explore-kit snapshot: ") and "\n" not in err and "Traceback" not in err
    assert not (tmp_path / "x.png").exists()
    expected = {"missing": "does not exist", "not_rrd": "is not a Rerun recording",
                "episode": "episode 7", "root": "'spin'", "suffix": ".png or .gif"}[case]
    assert expected in err


def test_errors_are_value_errors_for_the_api(tmp_path):
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"\x00" * 64)
    with pytest.raises(SnapshotError):
        read_episode(bad)
    with pytest.raises(FileNotFoundError):
        snapshot(tmp_path / "missing.rrd", tmp_path / "x.png")
