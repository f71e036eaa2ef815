"""Recordings: a real Map-2 run logged to a .rrd file, verified and read back with Rerun's reader.

No viewer is ever opened (EXPLORE_KIT_NO_VIEWER=1, or a stand-in for Rerun's notebook viewer).
Every `.rrd` file a test writes must pass `rerun rrd verify` (the autouse fixture below).
"""

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import explore_kit
from explore_kit.show import recording
from explore_kit.show.recording import Recorder, read_recording, recording_properties
from explore_kit.show.recording.blueprints import _view_aspect
from explore_kit.show.recording.columns import thinned_prefixes
from explore_kit.world.sim import beam_angles_rad

DESIGN_ENTITIES = ["/world/map", "/world/explored", "/world/robot", "/world/robot/scan",
                   "/world/trajectory", "/scan/ranges", "/curves/steps"]
PROPERTIES = {"map": "map2", "reward": "curiosity", "seed": 7,
              "config": {"episodes": 3, "gamma": 0.99}}


def drive(recorder: Recorder, env, *, episodes: int, max_steps: int, seed: int, root: str = "") -> int:
    """Random actions on `env`, every step logged like train.run_episode does; returns steps logged."""
    rng = np.random.default_rng(seed)
    logged = 0
    for episode in range(episodes):
        env.reset(seed=seed + episode)
        recorder.log_step(episode=episode, step=0, pose=env.pose, ranges=env.ranges,
                          scan_xy=env.scan_points(), explored=env.coverage.explored,
                          reward_extrinsic=0.0, reward_intrinsic=0.0, root=root)
        logged += 1
        ret = 0.0
        for _ in range(max_steps):
            _, reward, terminated, truncated, info = env.step(int(rng.integers(3)))
            ret += reward
            recorder.log_step(episode=episode, step=info["step"], pose=env.pose, ranges=env.ranges,
                              scan_xy=env.scan_points(), explored=env.coverage.explored,
                              reward_extrinsic=reward, reward_intrinsic=0.01, root=root)
            logged += 1
            if terminated or truncated:
                break
        recorder.log_episode({"episode": episode, "steps": info["step"], "return_extrinsic": ret,
                              "return_intrinsic": math.nan, "coverage": info["coverage"],
                              "coverage_m2": info["coverage_m2"], "epsilon": 0.5}, root=root)
    return logged


@pytest.fixture(scope="module")
def env():
    env = explore_kit.ExploreEnv("map2")
    yield env
    env.close()


@pytest.fixture(scope="module")
def run(env, tmp_path_factory):
    """A 3-episode random run on Map-2, recorded to a file: (path, steps logged)."""
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    with Recorder(path, properties=PROPERTIES) as recorder:
        recorder.log_map(env.map)
        steps = drive(recorder, env, episodes=3, max_steps=30, seed=3)
    return path, steps


def rows(store, entity: str, static: bool = False) -> list[dict]:
    """Rows logged at `entity` (temporal ones, or the static ones), as dicts, in time order."""
    out = []
    for chunk in store.stream().to_chunks():
        if chunk.entity_path == entity and chunk.is_static == static:
            out += chunk.to_record_batch().to_pylist()
    return sorted(out, key=lambda r: (r.get("total_step") or 0, r.get("step") or 0))


def rerun_cli() -> str:
    """The `rerun` command installed next to this Python."""
    cli = Path(sys.executable).parent / "rerun"
    if not cli.exists():
        pytest.skip("the rerun CLI is not installed next to this Python")
    return str(cli)


def verify(*paths) -> None:
    """`rerun rrd verify` accepts every file (footers included)."""
    result = subprocess.run([rerun_cli(), "rrd", "verify", *map(str, paths)], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "verified without error" in result.stdout + result.stderr


@pytest.fixture(autouse=True)
def every_written_recording_passes_rerun_verify(tmp_path):
    """After each test, every `.rrd` file it wrote under its tmp_path passes `rerun rrd verify`
    (the module's shared run is checked by test_file_passes_rerun_verify)."""
    yield
    written = sorted(p for p in tmp_path.rglob("*.rrd") if p.is_file())
    if written:
        verify(*written)


def test_file_passes_rerun_verify(run):
    verify(run[0])


def test_design_entities_and_timelines_are_present(run):
    path, _ = run
    schema = read_recording(path).schema()
    assert set(DESIGN_ENTITIES) <= set(schema.entity_paths())
    timelines = {column.name for column in schema.index_columns()}
    assert {"episode", "step", "total_step"} <= timelines


def test_one_scan_and_one_ranges_row_per_logged_step(run):
    path, steps = run
    store = read_recording(path)
    assert len(rows(store, "/world/robot/scan")) == steps
    assert len(rows(store, "/scan/ranges")) == steps
    assert len(rows(store, "/world/robot")) == steps


def test_ranges_read_back_as_logged(env, tmp_path):
    """The bar chart holds the 200 ranges in [0, 1] (float16: three digits)."""
    path = tmp_path / "ranges.rrd"
    env.reset(seed=0)
    with Recorder(path) as recorder:
        recorder.log_map(env.map)
        recorder.log_step(episode=0, step=0, pose=env.pose, ranges=env.ranges, scan_xy=env.scan_points(),
                          explored=env.coverage.explored, reward_extrinsic=0.0, reward_intrinsic=0.0)
    (row,) = rows(read_recording(path), "/scan/ranges")
    tensor = row["BarChart:values"][0]
    assert tensor["shape"] == [200]
    values = np.array(tensor["buffer"], dtype=np.float32)
    np.testing.assert_allclose(values, env.ranges, atol=1e-3)


def test_batched_columns_match_rerun_own_conversion():
    """The batch fast paths give what Rerun's own per-row conversion gives."""
    import pyarrow as pa
    import rerun as rr

    from explore_kit.show.recording import columns

    vectors = np.random.default_rng(0).random((5, 7)).astype(np.float16)
    own = pa.concat_arrays([rr.components.TensorDataBatch(v).as_arrow_array() for v in vectors])
    assert columns.vector_rows(vectors).to_pylist() == own.to_pylist()
    points = np.random.default_rng(1).random((9, 3)).astype(np.float32)
    strips = columns.rows_of(rr.components.LineStrip3DBatch, points, np.array([1, 3, 5]))
    own = rr.components.LineStrip3DBatch([points[:1], points[1:4], points[4:]]).as_arrow_array()
    assert strips.type == own.type and strips.to_pylist() == own.to_pylist()


def test_ranges_fall_back_to_rerun_conversion(env, tmp_path, monkeypatch):
    """Where the fast path does not match Rerun's layout, each row goes through Rerun."""
    from explore_kit.show.recording import columns

    monkeypatch.setattr(columns, "_vector_rows_checked", [False])
    path = tmp_path / "fallback.rrd"
    env.reset(seed=0)
    with Recorder(path) as recorder:
        recorder.log_map(env.map)
        for step in range(2):
            recorder.log_step(episode=0, step=step, pose=env.pose, ranges=env.ranges,
                              scan_xy=env.scan_points(), explored=None, reward_extrinsic=0.0,
                              reward_intrinsic=0.0)
    for row in rows(read_recording(path), "/scan/ranges"):
        np.testing.assert_allclose(row["BarChart:values"][0]["buffer"], env.ranges, atol=1e-3)


def test_explored_is_logged_only_when_it_changes(run):
    path, steps = run
    explored = rows(read_recording(path), "/world/explored")
    assert 3 <= len(explored) < steps  # at least the first step of each episode
    grids = [bytes(r["GridMap:data"][0]) for r in explored]
    assert all(a != b for a, b in zip(grids, grids[1:]))


def test_explored_repeats_are_skipped(env, tmp_path):
    path = tmp_path / "same.rrd"
    env.reset(seed=0)
    grid = env.coverage.explored.copy()
    with Recorder(path) as recorder:
        recorder.log_map(env.map)
        for step in range(5):
            if step == 3:
                grid[grid.shape[0] // 2, :] = True
            recorder.log_step(episode=0, step=step, pose=env.pose, ranges=env.ranges,
                              scan_xy=env.scan_points(), explored=grid,
                              reward_extrinsic=0.0, reward_intrinsic=0.0)
    explored = rows(read_recording(path), "/world/explored")
    assert [r["step"] for r in explored] == [0, 3]


def test_map_is_placed_in_world_metres_with_row_zero_on_top(env, run):
    path, _ = run
    (row,) = rows(read_recording(path), "/world/map", static=True)
    occ = env.map
    fmt = row["GridMap:format"][0]
    assert (fmt["height"], fmt["width"]) == occ.shape
    assert row["GridMap:cell_size"][0] == pytest.approx(occ.resolution_m)
    assert row["GridMap:translation"][0][:2] == pytest.approx(list(occ.origin_m))
    cells = np.frombuffer(bytes(row["GridMap:data"][0]), dtype=np.uint8).reshape(occ.shape)
    # GridMap draws image row 0 at the largest y, as OccupancyMap stores it: no flip.
    np.testing.assert_array_equal(cells == recording.MAP_OCCUPIED_VALUE, occ.occupied)


def test_robot_pose_and_path_follow_the_steps(run):
    path, _ = run
    store = read_recording(path)
    robot = rows(store, "/world/robot")
    quaternion = np.array(robot[-1]["Transform3D:quaternion"][0])
    assert quaternion[:2] == pytest.approx([0.0, 0.0]) and np.linalg.norm(quaternion) == pytest.approx(1.0)
    trajectory = rows(store, "/world/trajectory")
    first_of_episode = [r for r in trajectory if r["step"] == 0]
    assert len(first_of_episode) == 3
    assert all(len(r["LineStrips3D:strips"][0]) == 1 for r in first_of_episode)  # a new path
    total = [r["total_step"] for r in trajectory]
    assert total == sorted(total) and total[-1] > max(r["step"] for r in trajectory)


def test_thinned_paths_keep_recent_points():
    index, sizes = thinned_prefixes(np.array([1, 9, 13]), keep=8, stride=4)
    rows_ = np.split(index, np.cumsum(sizes)[:-1])
    assert [list(r) for r in rows_] == [[0], list(range(9)), [0, 4, *range(5, 13)]]


def test_curves_skip_missing_and_nan_values(run):
    path, _ = run
    store = read_recording(path)
    entities = store.schema().entity_paths()
    assert "/curves/return_intrinsic" not in entities  # NaN in every row
    assert "/curves/loss_q" not in entities  # never given
    steps = rows(store, "/curves/steps")
    assert [r["episode"] for r in steps] == [0, 1, 2]
    assert all(r["Scalars:scalars"][0] >= 1 for r in steps)


def test_properties_say_what_the_file_is(run):
    path, _ = run
    props = recording_properties(path)
    assert props["kit_version"] == explore_kit.__version__
    assert props["map"] == "map2" and props["seed"] == 7 and props["reward"] == "curiosity"
    assert json.loads(props["config"]) == PROPERTIES["config"]


def test_file_carries_a_blueprint(run):
    from rerun.chunk import RrdReader

    path, _ = run
    assert RrdReader(path).blueprints()


def test_missing_folder_is_refused_before_anything_is_written(tmp_path):
    missing = tmp_path / "no_such_folder" / "run.rrd"
    with pytest.raises(FileNotFoundError, match="does not exist"):
        Recorder(missing)
    assert not missing.parent.exists()
    with pytest.raises(ValueError, match=r"\.rrd"):
        Recorder(tmp_path / "run.txt")
    folder = tmp_path / "dir.rrd"
    folder.mkdir()
    with pytest.raises(ValueError, match="folder"):
        recording.check_recording_path(folder)


def test_two_roots_live_side_by_side(env, tmp_path):
    path = tmp_path / "both.rrd"
    with Recorder(path, blueprint="side_by_side") as recorder:
        for seed, root in enumerate(("curiosity", "extrinsic")):
            recorder.log_map(env.map, root=root)
            drive(recorder, env, episodes=1, max_steps=5, seed=seed, root=root)
        assert recorder.roots == ("curiosity", "extrinsic")
    entities = set(read_recording(path).schema().entity_paths())
    for root in ("curiosity", "extrinsic"):
        assert {f"/{root}{e}" for e in DESIGN_ENTITIES} <= entities
    assert "/world/map" not in entities
    assert recording.roots_in(path) == ("curiosity", "extrinsic")


def test_closed_recorder_refuses_more_data(env, tmp_path):
    recorder = Recorder(tmp_path / "closed.rrd")
    recorder.close()
    recorder.close()  # twice is fine
    with pytest.raises(RuntimeError, match="closed"):
        recorder.log_map(env.map)


def test_blueprints_for_the_paper_figures():
    import rerun.blueprint as rrb

    for fig in (5, 6, 7):
        assert isinstance(recording.figure_blueprint(fig), rrb.Blueprint)
    assert isinstance(recording.side_by_side_blueprint(), rrb.Blueprint)
    assert isinstance(recording.default_blueprint(("curiosity", "extrinsic")), rrb.Blueprint)
    with pytest.raises(ValueError, match="fig"):
        recording.figure_blueprint(4)
    with pytest.raises(ValueError, match="blueprint"):
        Recorder(None, blueprint="fig8")


def eye_position(view) -> list:
    """(x, y, z) [m] of a Spatial3DView's blueprint camera."""
    return view.properties["EyeControls3D"].position.as_arrow_array().to_pylist()[0]


def test_map_camera_frames_the_whole_map_with_a_margin(env):
    """Rerun's 3D eye sees 55 degrees vertically: the camera height fits the map for the view's
    width / height, with FIT_MARGIN to spare, where 1.0 * max(w, h) cut Map-2 off."""
    extent = recording.MapExtent.of(env.map)
    half_fov = math.tan(recording.VIEW_FOV_Y_RAD / 2)
    for aspect in (0.45, 0.7, 1.0, 1.45, 2.2):
        height_m = recording.camera_height_m(extent, aspect)
        seen_h = 2 * height_m * half_fov
        seen_w = aspect * seen_h
        fit = min(seen_w / extent.width_m, seen_h / extent.height_m)
        assert fit == pytest.approx(recording.FIT_MARGIN)  # whole map, margin, no more
    view = recording.map_view("", extent, aspect=0.7)
    x, y, z = eye_position(view)
    assert (x, y) == pytest.approx(extent.center_m)
    assert z == pytest.approx(recording.camera_height_m(extent, 0.7))
    assert z > 1.3 * max(extent.width_m, extent.height_m)
    # A taller viewer (notebook 00 uses height=640) makes the map view narrower: camera higher.
    assert _view_aspect(3 / 5, 1.0, (640, 640)) < _view_aspect(3 / 5, 1.0)
    with pytest.raises(ValueError, match="aspect"):
        recording.camera_height_m(extent, 0.0)


class FakeViewer:
    """Stands in for rerun.notebook.Viewer: remembers what it was given and whether it was shown."""

    made: list = []

    def __init__(self, *, recording, width, height, blueprint):
        self.recording, self.width, self.height, self.blueprint = recording, width, height, blueprint
        self.displayed = 0
        FakeViewer.made.append(self)

    def display(self):
        self.displayed += 1


@pytest.fixture
def fake_viewer(monkeypatch):
    import rerun.notebook

    monkeypatch.setattr(rerun.notebook, "Viewer", FakeViewer)
    monkeypatch.delenv("EXPLORE_KIT_NO_VIEWER", raising=False)
    FakeViewer.made = []
    return FakeViewer


def test_notebook_viewer_shows_a_file_with_its_roots_and_a_memory_recorder_live(env, fake_viewer, run):
    import rerun as rr
    import rerun.blueprint as rrb

    assert os.environ.get("RERUN_NOTEBOOK_ASSET")  # set when the module was imported
    recording.show_in_notebook(run[0], height=640)
    (shown,) = fake_viewer.made
    assert shown.displayed == 1 and shown.height == 640
    assert isinstance(shown.blueprint, rrb.Blueprint)
    assert isinstance(shown.recording, rr.RecordingStream)  # a stream replaying the file
    memory = Recorder(None, properties={"map": "map2"}, blueprint="fig6")
    memory.log_map(env.map)
    recording.show_in_notebook(memory)
    live = fake_viewer.made[-1]
    assert live.recording is memory.stream and live.displayed == 1  # follows the recorder
    assert isinstance(live.blueprint, rrb.Blueprint)
    memory.close()


def test_notebook_viewer_is_not_made_with_no_viewer_set(env, fake_viewer, monkeypatch, tmp_path, run):
    monkeypatch.setenv("EXPLORE_KIT_NO_VIEWER", "1")
    memory = Recorder(None, properties={"map": "map2"})
    memory.log_map(env.map)
    started = time.perf_counter()
    recording.show_in_notebook(memory)
    recording.show_in_notebook(run[0])
    assert time.perf_counter() - started < 1.0
    assert fake_viewer.made == []
    with pytest.raises(FileNotFoundError):
        recording.show_in_notebook(tmp_path / "missing.rrd")
    memory.close()


def test_total_step_counts_episodes_whose_steps_were_not_logged(env, tmp_path):
    """Training logs steps only every Nth episode; rows of the others still advance total_step."""
    path = tmp_path / "sparse.rrd"
    env.reset(seed=0)
    state = dict(pose=env.pose, ranges=env.ranges, scan_xy=env.scan_points(),
                 explored=env.coverage.explored, reward_extrinsic=0.0, reward_intrinsic=0.0)
    with Recorder(path) as recorder:
        recorder.log_map(env.map)
        for step in range(3):
            recorder.log_step(episode=0, step=step, **state)
        recorder.log_episode({"episode": 0, "steps": 2})
        recorder.log_episode({"episode": 1, "steps": 10})  # not recorded step by step
        recorder.log_step(episode=2, step=0, **state)
    robot = rows(read_recording(path), "/world/robot")
    # Episode 0 has 3 rows (0..2), episode 1 has 11 (3..13): episode 2's reset is at 14.
    assert [(r["episode"], r["step"], r["total_step"]) for r in robot] == [
        (0, 0, 0), (0, 1, 1), (0, 2, 2), (2, 0, 14)]
    steps = rows(read_recording(path), "/curves/steps")
    assert [r["total_step"] for r in steps] == [2, 13]  # at the last step of each episode


def test_total_step_is_strictly_increasing_across_episodes(env, tmp_path):
    """An episode of N steps has N + 1 rows (reset, steps 1..N): the next reset comes after them.

    Before, the offset grew by N only, so a reset shared its total_step with the previous
    episode's last step and the viewer averaged e.g. a collision's -100 with the reset's 0.
    An episode whose steps were not logged (train's record_every) still takes its N + 1.
    """
    path = tmp_path / "boundaries.rrd"
    rng = np.random.default_rng(5)
    unlogged_steps = 7
    with Recorder(path) as recorder:
        recorder.log_map(env.map)
        for episode in range(4):
            if episode == 1:
                recorder.log_episode({"episode": 1, "steps": unlogged_steps})
                continue
            env.reset(seed=episode)
            recorder.log_step(episode=episode, step=0, pose=env.pose, ranges=env.ranges,
                              scan_xy=env.scan_points(), explored=env.coverage.explored,
                              reward_extrinsic=0.0, reward_intrinsic=0.0)
            for _ in range(12):
                _, reward, terminated, truncated, info = env.step(int(rng.integers(3)))
                recorder.log_step(episode=episode, step=info["step"], pose=env.pose,
                                  ranges=env.ranges, scan_xy=env.scan_points(),
                                  explored=env.coverage.explored, reward_extrinsic=reward,
                                  reward_intrinsic=0.0)
                if terminated or truncated:
                    break
            recorder.log_episode({"episode": episode, "steps": info["step"]})
    store = read_recording(path)
    scan = sorted(rows(store, "/world/robot/scan"), key=lambda r: (r["episode"], r["step"]))
    total = [r["total_step"] for r in scan]
    assert len(scan) > 3 and {r["episode"] for r in scan} == {0, 2, 3}
    assert all(a < b for a, b in zip(total, total[1:])), total
    assert len(set(total)) == len(total)
    for kind in ("extrinsic", "intrinsic"):  # one reward per total_step: nothing averaged
        reward_times = [r["total_step"] for r in rows(store, f"/rewards/{kind}")]
        assert len(set(reward_times)) == len(reward_times) == len(scan)
    last = {e: max(r["total_step"] for r in scan if r["episode"] == e) for e in (0, 2)}
    first = {e: min(r["total_step"] for r in scan if r["episode"] == e) for e in (0, 2, 3)}
    assert first[0] == 0
    assert first[2] == last[0] + 1 + (unlogged_steps + 1)  # episode 1's rows are counted
    assert first[3] == last[2] + 1
    curves = rows(store, "/curves/steps")
    assert [r["episode"] for r in curves] == [0, 1, 2, 3]
    assert curves[0]["total_step"] == last[0] and curves[2]["total_step"] == last[2]
    assert curves[1]["total_step"] == last[0] + 1 + unlogged_steps


def test_explored_grid_must_match_the_map(env, tmp_path):
    with Recorder(tmp_path / "bad.rrd") as recorder:
        recorder.log_map(env.map)
        with pytest.raises(ValueError, match="explored"):
            recorder.log_step(episode=0, step=0, pose=env.pose, ranges=env.ranges,
                              scan_xy=env.scan_points(), explored=np.zeros((3, 3), bool),
                              reward_extrinsic=0.0, reward_intrinsic=0.0)


def to_world(points_xy: np.ndarray, pose) -> np.ndarray:
    """Robot-frame points [m] placed in the world by the pose (x [m], y [m], heading [rad])."""
    x, y, heading = pose
    c, s = math.cos(heading), math.sin(heading)
    return np.stack([x + c * points_xy[:, 0] - s * points_xy[:, 1],
                     y + s * points_xy[:, 0] + c * points_xy[:, 1]], axis=1)


def test_scan_is_a_child_of_the_robot_in_the_robot_frame(env, tmp_path):
    """The scan lives at world/robot/scan: beam i's hit is at range_i * max_range * (cos, sin)
    of its angle, and the robot's Transform3D (the pose) puts it where env.scan_points() says."""
    path = tmp_path / "frame.rrd"
    env.reset(seed=2)
    pose, ranges = env.pose, env.ranges.copy()
    assert abs(math.sin(pose[2])) > 0.1  # a turned robot: the frames differ
    with Recorder(path) as recorder:
        recorder.log_map(env.map)
        recorder.set_lidar(beam_angles_rad(env.config), env.config.max_range_m)
        recorder.log_step(episode=0, step=0, pose=pose, ranges=ranges, scan_xy=None,
                          explored=env.coverage.explored, reward_extrinsic=0.0, reward_intrinsic=0.0)
    store = read_recording(path)
    assert "/world/robot/scan" in store.schema().entity_paths()
    assert "/world/scan" not in store.schema().entity_paths()
    (row,) = rows(store, "/world/robot/scan")
    points = np.array(row["Points3D:positions"])
    hit = ranges < 1.0
    beam = int(np.flatnonzero(hit)[0])              # a known beam: the first that hits
    angle = beam_angles_rad(env.config)[beam]
    dist = ranges[beam] * env.config.max_range_m
    np.testing.assert_allclose(points[0], [dist * math.cos(angle), dist * math.sin(angle),
                                           recording.SCAN_Z_M], atol=1e-4)
    assert len(points) == hit.sum()
    (robot,) = rows(store, "/world/robot")
    assert robot["Transform3D:translation"][0][:2] == pytest.approx(pose[:2], abs=1e-5)
    qz, qw = robot["Transform3D:quaternion"][0][2:]
    assert 2 * math.atan2(qz, qw) == pytest.approx(pose[2], abs=1e-5)
    np.testing.assert_allclose(to_world(points[:, :2], pose), env.scan_points(), atol=1e-4)


def test_scan_given_in_the_world_is_stored_in_the_robot_frame(env, tmp_path):
    """log_step(scan_xy=env.scan_points()) and set_lidar + scan_xy=None store the same points."""
    env.reset(seed=1)
    for name, scan_xy in (("given.rrd", env.scan_points()), ("computed.rrd", None)):
        with Recorder(tmp_path / name) as recorder:
            recorder.log_map(env.map)
            recorder.set_lidar(env.world.beam_angles, env.config.max_range_m)
            recorder.log_step(episode=0, step=0, pose=env.pose, ranges=env.ranges, scan_xy=scan_xy,
                              explored=env.coverage.explored, reward_extrinsic=0.0, reward_intrinsic=0.0)
    given, computed = (np.array(rows(read_recording(tmp_path / name), "/world/robot/scan")[0]
                                ["Points3D:positions"]) for name in ("given.rrd", "computed.rrd"))
    np.testing.assert_allclose(given, computed, atol=1e-4)
    np.testing.assert_allclose(to_world(given[:, :2], env.pose), env.scan_points(), atol=1e-4)
    with pytest.raises(ValueError, match="set_lidar"):
        Recorder(None).log_step(episode=0, step=0, pose=env.pose, ranges=env.ranges, scan_xy=None,
                                explored=None, reward_extrinsic=0.0, reward_intrinsic=0.0)
