import numpy as np
import pytest
from PIL import Image

from explore_kit.maps import OccupancyMap, builtin_map_names, load_map, merge_into_rectangles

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
