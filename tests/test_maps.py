import numpy as np
import pytest
from PIL import Image

from explore_kit.world import maps
from explore_kit.config import EnvConfig
from explore_kit.world.maps import (
    MAX_CELLS, MAX_WALL_RECTANGLES, OccupancyMap, builtin_map_names, check_start,
    count_wall_rectangles, load_map, merge_into_rectangles,
)

GOOD = """\
name: tiny
resolution: 0.5
start: [0.75, 0.75, 0.0]
grid: |
  #####
  #...#
  #.#.#
  #...#
  #####
"""


def test_ascii_map_loads_with_row_zero_on_top(write_map):
    m = load_map(write_map(GOOD))
    assert m.shape == (5, 5) and m.resolution_m == 0.5 and m.name == "tiny"
    assert m.occupied[2, 2] and not m.occupied[1, 1]
    # Cell (row 3, col 1) is the lower-left free cell: centre at x=0.75, y=0.75.
    assert m.world_to_cell(0.75, 0.75) == (3, 1)
    assert m.cell_to_world(3, 1) == (0.75, 0.75)
    assert m.is_free(0.75, 0.75) and not m.is_free(1.25, 1.25)
    assert m.free_area_m2 == pytest.approx(8 * 0.25)


def test_builtin_maps_load_and_map2_is_not_smaller():
    names = builtin_map_names()
    assert {"map1", "map2", "real/tb3_sandbox", "real/depot"} <= set(names)
    map1, map2 = load_map("map1"), load_map("map2")
    assert map1.start is not None and map2.start is not None
    assert map2.free_area_m2 >= map1.free_area_m2
    assert not np.array_equal(map1.occupied.shape, map2.occupied.shape) or (map1.occupied != map2.occupied).any()


def test_real_ros_maps_load():
    tb3 = load_map("real/tb3_sandbox")
    depot = load_map("real/depot")
    assert tb3.shape == (384, 384) and tb3.resolution_m == 0.05
    assert tb3.origin_m == (-10.0, -10.0)
    assert depot.shape == (307, 604)
    for m in (tb3, depot):
        free = (~m.occupied).mean()
        assert 0.03 < free < 0.99  # a real floor plan, neither empty nor solid


def test_ros_map_thresholds_and_unknown_cells(write_map, tmp_path):
    # 0 = black = occupied, 254 = white = free, 205 = grey = unknown -> a wall.
    Image.fromarray(np.array([[0, 254, 205]], dtype=np.uint8)).save(tmp_path / "m.pgm")
    m = load_map(write_map("image: m.pgm\nresolution: 0.1\norigin: [1.0, 2.0, 0.0]\n"
                           "negate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n"))
    assert m.occupied.tolist() == [[True, False, True]]
    assert m.origin_m == (1.0, 2.0)


def test_merged_rectangles_cover_exactly_the_walls():
    rng = np.random.default_rng(0)
    occ = rng.random((40, 50)) < 0.3
    cover = np.zeros_like(occ, dtype=int)
    for r, c, h, w in merge_into_rectangles(occ):
        cover[r:r + h, c:c + w] += 1
    assert np.array_equal(cover, occ.astype(int))  # every wall once, no free cell
    assert len(merge_into_rectangles(load_map("real/tb3_sandbox").occupied)) < 2000


def test_random_free_pose_keeps_clearance():
    m = load_map("map1")
    rng = np.random.default_rng(1)
    for _ in range(50):
        x, y, heading = m.sample_free_pose(rng, clearance_m=0.45)
        for dx in (-0.45, 0.0, 0.45):
            for dy in (-0.45, 0.0, 0.45):
                assert m.is_free(x + dx, y + dy)


@pytest.mark.parametrize("text, words", [
    ("grid: [unclosed\n", "not valid YAML"),
    ("resolution: 0.5\n", "neither a 'grid' nor an 'image'"),
    ("resolution: 0.5\ngrid: |\n  ###\n  #x#\n  ###\n", "unknown character 'x'"),
    ("resolution: 0.5\ngrid: |\n  ###\n  #.\n  ###\n", "row 1 has 2 characters"),
    ("resolution: 0.5\ngrid: |\n  ###\n  ###\n", "no free cell"),
    ("resolution: 0.5\nstart: [0.25, 0.25, 0]\ngrid: |\n  ###\n  #.#\n  ###\n", "inside a wall"),
    ("resolution: -1\ngrid: |\n  ###\n  #.#\n  ###\n", "'resolution' must be positive"),
    ("resolution: fine\ngrid: |\n  ###\n  #.#\n  ###\n", "'resolution' must be a number"),
    ("resolution: 0.5\nstart: [1, 2]\ngrid: |\n  ###\n  #.#\n  ###\n", "'start' must be a list of 3"),
    ("image: gone.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "does not exist"),
    # Not finite, or out of bounds: NaN poses never collide, 1e-9 m cells end in a MemoryError.
    ("resolution: .nan\ngrid: |\n  ###\n  #.#\n  ###\n", "'resolution' must be a finite number"),
    ("resolution: .inf\ngrid: |\n  ###\n  #.#\n  ###\n", "'resolution' must be a finite number"),
    ("resolution: 1" + "0" * 400 + "\ngrid: |\n  ###\n  #.#\n  ###\n", "must be a finite number"),
    ("resolution: 1.0e-9\ngrid: |\n  ###\n  #.#\n  ###\n", "'resolution' must be between 0.001 and 1.0 m"),
    ("resolution: 5\ngrid: |\n  ###\n  #.#\n  ###\n", "'resolution' must be between 0.001 and 1.0 m"),
    ("resolution: 0.5\norigin: [.nan, 0]\ngrid: |\n  ###\n  #.#\n  ###\n",
     "'origin' must be a list of 2 finite numbers"),
    ("resolution: 0.5\nstart: [0.75, 0.75, .nan]\ngrid: |\n  ###\n  #.#\n  ###\n",
     "'start' must be a list of 3 finite numbers"),
    ("resolution: 0.5\nstart: [-.inf, 0.75, 0]\ngrid: |\n  ###\n  #.#\n  ###\n",
     "'start' must be a list of 3 finite numbers"),
])
def test_bad_map_files_name_the_file_and_the_problem(write_map, text, words):
    path = write_map(text)
    with pytest.raises((ValueError, FileNotFoundError)) as err:
        load_map(path)
    message = str(err.value)
    assert words in message and str(path) in message
    assert "\n" not in message


def test_ros_thresholds_out_of_range(write_map, tmp_path):
    Image.fromarray(np.full((4, 4), 254, dtype=np.uint8)).save(tmp_path / "m.pgm")
    path = write_map("image: m.pgm\nresolution: 0.05\noccupied_thresh: 0.2\nfree_thresh: 0.5\n")
    with pytest.raises(ValueError, match="free_thresh < occupied_thresh"):
        load_map(path)


def test_unreadable_image(write_map, tmp_path):
    (tmp_path / "m.pgm").write_bytes(b"not an image")
    with pytest.raises(ValueError, match="could not be read"):
        load_map(write_map("image: m.pgm\nresolution: 0.05\n"))


def test_missing_file_and_unknown_name():
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_map("/nonexistent/map.yaml")
    with pytest.raises(FileNotFoundError, match="No map named 'map9'"):
        load_map("map9")


def test_an_occupancy_map_passes_through():
    m = OccupancyMap(np.zeros((3, 3), bool), 1.0)
    assert load_map(m) is m


@pytest.mark.parametrize("line, words", [
    ("resolution: .nan\n", "'resolution' must be a finite number"),
    ("resolution: 0.0000001\n", "'resolution' must be between 0.001 and 1.0 m"),
    ("resolution: 0.05\norigin: [0.0, .inf, 0.0]\n", "'origin' must be a list of 3 finite numbers"),
    ("resolution: 0.05\noccupied_thresh: .nan\n", "'occupied_thresh' must be a finite number"),
    ("resolution: 0.05\nstart: [.nan, 0.1, 0.0]\n", "'start' must be a list of 3 finite numbers"),
])
def test_ros_maps_need_finite_numbers_and_a_sane_resolution(write_map, tmp_path, line, words):
    Image.fromarray(np.full((4, 4), 254, dtype=np.uint8)).save(tmp_path / "m.pgm")
    path = write_map("image: m.pgm\n" + line)
    with pytest.raises(ValueError) as err:
        load_map(path)
    assert words in str(err.value) and str(path) in str(err.value)


def test_in_memory_maps_are_checked_too():
    with pytest.raises(ValueError, match="Map 'nan map': 'resolution' must be a finite number"):
        load_map(OccupancyMap(np.zeros((3, 3), bool), float("nan"), name="nan map"))
    with pytest.raises(ValueError, match="'origin' must hold finite numbers"):
        load_map(OccupancyMap(np.zeros((3, 3), bool), 0.5, origin_m=(0.0, float("inf"))))
    with pytest.raises(ValueError, match="'start' must hold finite numbers"):
        load_map(OccupancyMap(np.zeros((3, 3), bool), 0.5, start=(0.75, 0.75, float("nan"))))
    with pytest.raises(ValueError, match="must be between 0.001 and 1.0 m"):
        load_map(OccupancyMap(np.zeros((3, 3), bool), 1e-9))
    with pytest.raises(ValueError, match="2-D bool array"):
        load_map(OccupancyMap(np.zeros((3, 3), int), 0.5))


def test_a_grid_over_the_cell_limit_is_refused_before_it_is_decoded(write_map, tmp_path):
    rows, cols = 4097, 4096  # one row more than MAX_CELLS = 4096 x 4096
    assert rows * cols > MAX_CELLS >= 4096 * 4096
    Image.fromarray(np.full((rows, cols), 254, dtype=np.uint8)).save(tmp_path / "big.png")
    path = write_map("image: big.png\nresolution: 0.05\n")
    with pytest.raises(ValueError, match=r"4097 x 4096 = 16,781,312 cells, more than the "
                                         r"16,777,216 the kit takes") as err:
        load_map(path)
    assert str(path) in str(err.value)


def test_an_ascii_grid_over_the_cell_limit_is_refused(write_map, monkeypatch):
    monkeypatch.setattr(maps, "MAX_CELLS", 8)
    path = write_map("resolution: 0.5\ngrid: |\n  ###\n  #.#\n  ###\n")
    with pytest.raises(ValueError, match=r"3 x 3 = 9 cells, more than the 8"):
        load_map(path)
    with pytest.raises(ValueError, match=r"Map 'map': the grid has 3 x 3 = 9 cells"):
        load_map(OccupancyMap(np.zeros((3, 3), bool), 0.5))


def scattered_walls(n: int) -> np.ndarray:
    """A grid with n single wall cells, none touching another: n rectangles (+4 for the frame)."""
    side = 2 * int(np.ceil(np.sqrt(n))) + 1
    occ = np.zeros((side, side), bool)
    cells = [(r, c) for r in range(1, side - 1, 2) for c in range(1, side - 1, 2)][:n]
    occ[tuple(np.array(cells).T)] = True
    return occ


def test_the_wall_rectangle_limit_is_pybullets_and_is_refused_in_one_sentence(write_map):
    import pybullet as p

    from explore_kit.world.sim import build_walls

    at_limit = scattered_walls(MAX_WALL_RECTANGLES - 4)
    over = scattered_walls(MAX_WALL_RECTANGLES - 3)
    assert count_wall_rectangles(at_limit) == MAX_WALL_RECTANGLES == 16_384
    assert count_wall_rectangles(over) == MAX_WALL_RECTANGLES + 1
    # The limit is pybullet's: one mesh of 8 vertices per rectangle, at most 131,072 vertices.
    client = p.connect(p.DIRECT)
    try:
        build_walls(load_map(OccupancyMap(at_limit, 0.25)), 0.5, client)
        with pytest.raises(p.error):
            build_walls(OccupancyMap(over, 0.25), 0.5, client)
    finally:
        p.disconnect(client)
    text = "\n".join("".join("#" if v else "." for v in row) for row in over)
    path = write_map("resolution: 0.25\ngrid: |\n" + "".join(f"  {line}\n" for line in text.splitlines()))
    with pytest.raises(ValueError) as err:
        load_map(path)
    assert str(err.value) == (
        f"Map file '{path}': its walls need 16,385 rectangles, more than the 16,384 one pybullet "
        f"mesh can hold (131,072 vertices, 8 a rectangle); merge scattered wall cells or use a "
        f"coarser grid.")
    with pytest.raises(ValueError, match="16,385 rectangles"):
        load_map(OccupancyMap(over, 0.25))


# --- start poses: the robot's body and the clearance --------------------------------------------

BODY = (0.45, 0.38)  # assets/diffbot.urdf, as sim.read_robot_spec reads it


def test_body_size_is_the_robots():
    from explore_kit.world.sim import read_robot_spec, robot_urdf_path

    spec = read_robot_spec(robot_urdf_path(EnvConfig().robot_urdf))
    assert (spec.body_length_m, spec.body_width_m) == BODY


@pytest.mark.parametrize("name", ["map1", "map2", "real/tb3_sandbox", "real/depot"])
def test_builtin_starts_pass_the_footprint_and_clearance_check(name):
    m = load_map(name)
    check_start(m, *BODY, EnvConfig().start_clearance_m)
    if m.start is not None:  # the real maps give none
        centre_m, _ = m.nearest_wall(*m.start[:2])
        gap_m, _ = m.body_gap(*m.start, *BODY)
        assert centre_m >= 0.45 and gap_m > 0.4


def test_a_start_whose_centre_is_free_but_whose_body_is_on_a_wall_is_refused():
    # Room of 0.25 m cells; the start is the centre of the free cell next to the west wall.
    occ = np.zeros((12, 12), bool)
    occ[:, 0] = occ[:, -1] = occ[0] = occ[-1] = True
    m = OccupancyMap(occ, 0.25, start=(0.375, 1.625, 0.0), name="room")
    assert m.is_free(0.375, 1.625)
    with pytest.raises(ValueError) as err:
        check_start(m, *BODY, 0.45)
    assert str(err.value) == (
        "Map 'room': start [0.375, 1.625, 0] is 0.125 m from the nearest wall (the cell centred at "
        "(0.125, 1.625) m), so the robot's 0.45 x 0.38 m body overlaps a wall, but a start needs "
        "0.45 m of clearance (EnvConfig.start_clearance_m).")


def test_the_body_check_uses_the_heading_when_the_clearance_is_small():
    # 0.21 m from the west wall: the 0.38 m wide body fits sideways, the 0.45 m long body does
    # not when it faces the wall; a clearance of 0.2 m alone would accept both.
    occ = np.zeros((12, 12), bool)
    occ[:, 0] = occ[:, -1] = occ[0] = occ[-1] = True
    along = OccupancyMap(occ, 0.25, start=(0.46, 1.5, np.pi / 2), name="room")
    facing = OccupancyMap(occ, 0.25, start=(0.46, 1.5, 0.0), name="room")
    check_start(along, *BODY, 0.2)
    with pytest.raises(ValueError) as err:
        check_start(facing, *BODY, 0.2, where="Map file 'room.yaml'")
    assert str(err.value) == (
        "Map file 'room.yaml': at start [0.46, 1.5, 0] the robot's 0.45 x 0.38 m body overlaps the "
        "wall cell centred at (0.125, 1.625) m, although its centre keeps the start clearance of "
        "0.2 m (EnvConfig.start_clearance_m) from the nearest wall, 0.210 m away.")
    assert check_start(OccupancyMap(occ, 0.25), *BODY, 0.45) is None  # no start, nothing to check


def test_body_gap_matches_a_dense_sampling_of_the_body_outline():
    m = load_map("map2")
    rng = np.random.default_rng(0)
    walls = np.argwhere(np.pad(m.occupied, 1, constant_values=True)) - 1
    wx, wy = m.cell_to_world(walls[:, 0], walls[:, 1])
    half, a, b = m.resolution_m / 2, BODY[0] / 2, BODY[1] / 2
    t = np.linspace(-1, 1, 201)
    outline = np.concatenate([np.stack([a * t, np.full_like(t, s * b)], 1) for s in (-1, 1)]
                             + [np.stack([np.full_like(t, s * a), b * t], 1) for s in (-1, 1)])
    for _ in range(200):
        x, y = rng.uniform(0, m.size_m[0]), rng.uniform(0, m.size_m[1])
        heading = rng.uniform(-np.pi, np.pi)
        gap, (cx, cy) = m.body_gap(x, y, heading, *BODY)
        c, s = np.cos(heading), np.sin(heading)
        px, py = x + c * outline[:, 0] - s * outline[:, 1], y + s * outline[:, 0] + c * outline[:, 1]
        d = np.hypot(np.maximum(np.abs(px[:, None] - wx) - half, 0),
                     np.maximum(np.abs(py[:, None] - wy) - half, 0))
        u, v = c * (wx - x) + s * (wy - y), -s * (wx - x) + c * (wy - y)
        if d.min() == 0 or ((np.abs(u) < a) & (np.abs(v) < b)).any():  # outline or body on a wall
            assert gap == 0
        else:  # the outline is outside every wall: the exact gap, found at the closest cell
            assert gap == pytest.approx(d.min(), abs=0.003)
            assert gap > 0 and (cx, cy) in set(zip(wx[d.min(0) <= gap + 0.003], wy[d.min(0) <= gap + 0.003]))
