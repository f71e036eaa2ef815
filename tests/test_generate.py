"""Generated training maps (explore_kit.world.generate): distinct, valid, seeded, round-tripped.

The 200 maps of seeds 0-199 are generated once for the module (about 30 ms each; `generate`
checks every map it returns); the kit's own, slower reach checks (the widest-path search on the
0.05 m lattice) run on a few of them.
"""

import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from explore_kit import cli
from explore_kit.config import EnvConfig
from explore_kit.world import generate as gen
from explore_kit.world import generate_checks as checks
from explore_kit.world import map_files
from explore_kit.world.maps import check_start, load_map
from explore_kit.world.reachable import (lattice_index, reachable_cells, robot_radii_m,
                                         tight_spots, unreachable_regions)
from explore_kit.world.starts import map_fingerprint

N_SEEDS = 200


@pytest.fixture(scope="module")
def maps():
    return [gen.generate(seed) for seed in range(N_SEEDS)]


def test_200_seeds_give_200_distinct_valid_maps(maps):
    digests = {hashlib.sha256(repr(m.shape).encode() + m.occupied.tobytes()).hexdigest() for m in maps}
    assert len(digests) == N_SEEDS
    lo, hi = checks.FREE_FRACTION_RANGE
    for seed, m in enumerate(maps):
        assert m.name == f"gen-{seed}"
        assert f"seed {seed}," in m.description
        assert f"version {gen.GENERATOR_VERSION}" in m.description
        assert m.resolution_m == gen.RESOLUTION_M and m.origin_m == (0.0, 0.0)
        assert lo <= float((~m.occupied).mean()) <= hi
        # The outer wall is closed and 0.5 m thick.
        assert m.occupied[:2].all() and m.occupied[-2:].all()
        assert m.occupied[:, :2].all() and m.occupied[:, -2:].all()
        (w0, w1), (h0, h1) = gen.SIZE_RANGE_M
        assert w0 <= m.size_m[0] <= w1 and h0 <= m.size_m[1] <= h1


def test_a_few_maps_pass_the_check_again_and_fail_when_a_door_narrows():
    occ, doors = gen.generate_with_doors(11)
    checks.check_generated(occ, doors)
    door = doors[0]
    occupied = occ.occupied.copy()
    if door.in_vertical_wall:  # leave 0.5 m of the door: the robot fits, but cannot turn there
        occupied[door.row0 + 2:door.row1, door.col0:door.col1] = True
    else:
        occupied[door.row0:door.row1, door.col0 + 2:door.col1] = True
    narrowed = type(occ)(occupied, occ.resolution_m, occ.origin_m, occ.start, occ.name)
    with pytest.raises(ValueError, match="gen-11"):
        checks.check_generated(narrowed, doors)


def test_same_seed_same_map_on_every_machine():
    a, b = gen.generate(3), gen.generate(3)
    assert a.occupied.tobytes() == b.occupied.tobytes()
    assert map_files.same_map(a, b)
    assert not map_files.same_map(a, gen.generate(4))
    # Pinned: PCG64 draws the same stream everywhere; a change here needs GENERATOR_VERSION + 1.
    assert map_fingerprint(gen.generate(0)) == "3f5b577671b8eb86"
    assert gen.generate(0).start == (10.875, 6.875, -math.pi / 2)
    assert map_fingerprint(gen.generate(2_000_000)) == "6acd2de6a8c16c1f"


def test_yaml_round_trip(tmp_path):
    for seed in (0, 5, 1_000_000):
        occ = gen.generate(seed)
        path = map_files.write_map_yaml(occ, tmp_path / f"gen-{seed}.yaml")
        back = load_map(path)
        assert map_files.same_map(back, occ), seed
        assert back.occupied.tobytes() == occ.occupied.tobytes()


def test_the_robot_passes_every_door_by_the_kits_own_reach(maps):
    """reachable.py's widest-path search on its 0.05 m lattice, from the start: with room to
    turn (the circumscribed radius) every door's middle is reached, the body covers all free
    space, and no passage is narrower than a turn needs."""
    radii = robot_radii_m()
    for seed in (0, 1, 2):
        occ, doors = gen.generate_with_doors(seed)
        assert map_files.same_map(occ, maps[seed])
        fine = reachable_cells(occ, [occ.start], radii["circumscribed_m"], fine=True)
        f = fine.shape[0] // occ.shape[0]
        for d in doors:
            assert d.width_cells * occ.resolution_m >= gen.door_min_m()
            x = (d.col0 + d.col1) / 2 * occ.resolution_m
            y = (occ.shape[0] - (d.row0 + d.row1) / 2) * occ.resolution_m
            row, col = lattice_index(occ, [(x - 1e-9, y - 1e-9)], f)
            assert fine[row[0], col[0]], (seed, d)
        for radius in (radii["half_width_m"], radii["circumscribed_m"]):
            assert unreachable_regions(occ, [occ.start], radius)[0] == 0.0
        assert tight_spots(occ, radii["circumscribed_m"], 2 * radii["half_width_m"]) == []


def test_the_fast_flood_fill_equals_reachable_cells(maps):
    radius = robot_radii_m()["circumscribed_m"]
    for occ in maps[:6]:
        fast, f = checks.reach_with_turn_room(occ, radius)
        kit = reachable_cells(occ, [occ.start], radius, lattice_m=occ.resolution_m / f, fine=True)
        assert np.array_equal(fast, kit)


def test_door_width_comes_from_the_robot():
    assert gen.door_min_m() == pytest.approx(0.585, abs=0.001)
    cells = gen._Cells.at(gen.RESOLUTION_M, EnvConfig())
    assert cells.door_min == 3  # 0.75 m at 0.25 m


def test_starts_are_valid(maps):
    config = EnvConfig()
    for m in maps[:50]:
        check_start(m, 0.45, 0.38, config.start_clearance_m)  # as ExploreEnv checks a map's start


def test_a_generated_map_drives_in_the_env():
    from explore_kit.world.env import ExploreEnv

    env = ExploreEnv(gen.generate(0))
    try:
        obs, info = env.reset(seed=0)
        assert obs.shape == (EnvConfig().n_beams,)
        env.step(0)
    finally:
        env.close()


def test_seed_ranges_do_not_overlap():
    assert gen.seed_split(0) == "train" and gen.seed_split(999_999) == "train"
    assert gen.seed_split(1_000_000) == "validation" and gen.seed_split(1_999_999) == "validation"
    assert gen.seed_split(2_000_000) == "test" and gen.seed_split(2**32 - 1) == "test"
    assert not set(gen.TRAIN_SEEDS) & set(range(1_000_000, 1_000_010))
    for bad in (-1, 2**32, True, 1.5, "3"):
        with pytest.raises(ValueError, match="seed"):
            gen.generate(bad)


def test_a_seed_that_cannot_give_a_valid_map_says_so_in_one_sentence():
    with pytest.raises(ValueError) as err:
        gen.generate(42, size_m=(2.0, 2.0))
    message = str(err.value)
    assert message.startswith("Generated-map seed 42 ") and message.count(". ") == 0
    assert f"{gen.MAX_ATTEMPTS} draws" in message


def test_cli_writes_a_map_and_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "m.yaml"
    assert cli.main(["generate-map", "--seed", "7", "--out", str(out)]) == 0
    assert map_files.same_map(load_map(out), gen.generate(7))
    before = out.read_bytes()
    assert cli.main(["generate-map", "--seed", "8", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "already exists" in err and "--overwrite" in err and err.count("\n") == 1
    assert out.read_bytes() == before
    assert cli.main(["generate-map", "--seed", "8", "--out", str(out), "--overwrite"]) == 0
    assert map_files.same_map(load_map(out), gen.generate(8))


def test_cli_refusals(tmp_path, capsys):
    bad = tmp_path / "small.yaml"
    assert cli.main(["generate-map", "--seed", "9", "--out", str(bad), "--size", "2x2"]) == 2
    err = capsys.readouterr().err
    assert "seed 9" in err and err.count("\n") == 1 and not bad.exists()
    assert cli.main(["generate-map", "--seed", "9", "--out", str(tmp_path / "m.txt")]) == 2
    assert ".yaml" in capsys.readouterr().err
    assert cli.main(["generate-map", "--seed", "9", "--out", str(bad), "--size", "big"]) == 2
    assert "WIDTHxHEIGHT" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        cli.main(["generate-map", "--seed", "-1", "--out", str(bad)])
    assert exit_.value.code != 0


def test_the_held_out_map_files_are_their_seeds_maps():
    folder = Path(__file__).resolve().parents[1] / "maps" / "heldout"
    files = sorted(folder.glob("gen-*.yaml"))
    assert len(files) == 20
    for path in files:
        seed = int(path.stem.split("-")[1])
        assert gen.seed_split(seed) == "test"
        assert map_files.same_map(load_map(str(path)), gen.generate(seed)), path.name
