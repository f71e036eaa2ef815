"""evaluate/worlds_agree: what the kit measures agrees between pybullet and the twin.

The verdict logic on made-up episodes, and the proof itself: results/worlds_agree.json (50 fixed
starts of every map, every baseline and the reference run's seed-0 policies, made by the
command its "command" names). A slice of it rerun here must give the same episodes (the file is
what the code makes now); the baselines agree on the paper's maps; that every row agrees is the
issue's target, not met yet: an xfail(strict) that names the rows that differ."""

import json
from pathlib import Path

import pytest

from explore_kit.evaluate.worlds_agree import (MEASURES, agreement, episodes_in_both, markdown,
                                               worlds_agree)
from explore_kit.store.manifest import cpu_platform, package_versions

RESULTS = Path(__file__).resolve().parent.parent / "results" / "worlds_agree.json"


def _rows(values_pybullet, values_twin):
    return {"pybullet": [{"x": v} for v in values_pybullet], "twin": [{"x": v} for v in values_twin]}


def test_equal_episodes_agree_and_a_shift_beyond_the_spread_and_five_percent_does_not():
    same = agreement(_rows([10, 12, 14, 16], [10, 12, 14, 16]), "x")
    assert same["diff"] == 0 and same["agree"]
    shifted = agreement(_rows([10, 12, 14, 16], [12, 14, 16, 18]), "x")  # +2 m², 15 %, decided
    assert shifted["ci_low"] > 0 and not shifted["agree"]
    small = agreement(_rows([100, 120, 140, 160], [101, 121, 141, 161]), "x")  # decided, but 0.8 %
    assert small["ci_low"] > 0 and small["relative"] < 0.05 and small["agree"]


def test_a_policy_runs_from_the_same_starts_in_both_worlds_and_the_table_says_so():
    rows = worlds_agree({"spin": ("baseline", "spin")}, ["map2"], n_starts=2, jobs=1)
    assert len(rows) == 1 and rows[0]["starts"] == 2
    assert set(rows[0]["episodes"]) == {"pybullet", "twin"}
    assert all(rows[0][m]["pybullet"] >= 0 for m in MEASURES)
    assert "| map2 | spin | 2 |" in markdown(rows)


def _proof() -> dict:
    return json.loads(RESULTS.read_text())


needs_proof = pytest.mark.skipif(not RESULTS.is_file(), reason="results/worlds_agree.json is not made yet")


@needs_proof
def test_the_committed_proof_covers_every_map_baseline_and_learned_policy():
    proof = _proof()
    assert {r["map"] for r in proof["rows"]} == {"map1", "map2", "real/tb3_sandbox", "real/depot"}
    assert all(r["starts"] == 50 for r in proof["rows"])
    policies = {r["policy"] for r in proof["rows"]}
    assert {"random", "spin", "reflex", "wall", "frontier"} <= policies
    assert {"curiosity seed 0", "extrinsic seed 0", "curiosity (paper pick) seed 0"} <= policies


@needs_proof
def test_the_baselines_agree_on_the_papers_maps():
    differ = [(r["map"], r["policy"], m) for r in _proof()["rows"] for m in MEASURES
              if r["map"] in ("map1", "map2") and not r["policy"].endswith("seed 0")
              and not r[m]["agree"]]
    assert not differ, differ


@needs_proof
@pytest.mark.xfail(strict=True, reason=(
    "measured at 0589006 and again with the fixed frontier explorer (results/worlds_agree.md): 29 of "
    "36 rows agree on all three measures; "
    "7 differ on one or two: curiosity seed 0 on map1, map2 and the depot and its paper pick on "
    "map1 (explored m² or steps), extrinsic seed 0 on map1 (collisions), spin and reflex on the "
    "TurtleBot3 sandbox (steps; the reflex collides in 14 of 50 episodes in the twin against 7)"))
def test_the_committed_proof_agrees_on_every_row_and_measure():
    differ = [(r["map"], r["policy"], m) for r in _proof()["rows"] for m in MEASURES if not r[m]["agree"]]
    assert not differ, differ


@needs_proof
def test_the_committed_proof_is_what_the_code_makes_now():
    """The first start of a baseline and a learned policy on every map, rerun here."""
    proof = _proof()
    root = RESULTS.parent.parent
    same_machine = proof["versions"] == package_versions() and proof["cpu"] == cpu_platform()
    checked = 0
    for row in proof["rows"]:
        if row["policy"] not in ("reflex", "curiosity seed 0"):
            continue
        spec = ("baseline", "reflex") if row["policy"] == "reflex" else (
            "learned", str(root / "results" / "curiosity_seed0" / "best.pt"))
        both = episodes_in_both(spec, row["map"], 1)
        for sim in ("pybullet", "twin"):
            if same_machine or row["policy"] == "reflex":  # a Q-network's argmax may flip elsewhere
                assert both[sim][0] == row["episodes"][sim][0], (row["map"], row["policy"], sim)
                checked += 1
    assert checked >= 8
