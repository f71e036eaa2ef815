"""The frontier explorer is the bar on maps nobody tuned it for: generated held-out maps.

Measured (scripts/frontier_on_generated.py, results/frontier_generated.md: 20 test-seed maps,
5 starts each, in the twin): the frontier explorer leads the reflex on 17 of 20 maps, by
+10.2 m² on average over maps, with 5 collisions in 100 episodes (the reflex 19). Here a
smaller sample of the same maps, in the twin."""

import pytest

from explore_kit.evaluate.generated_maps import (TEST_MAP_SEEDS, markdown, paired_over_maps,
                                                 run_on_generated)


@pytest.fixture(scope="module")
def rows():
    return run_on_generated(["frontier", "reflex"], TEST_MAP_SEEDS[:6], n_starts=3, sim="twin", jobs=1)


def test_the_frontier_explorer_explores_decidedly_more_than_the_reflex_on_generated_maps(rows):
    lead = paired_over_maps(rows, "frontier", "reflex")
    assert lead["maps"] == 6 and lead["ci_low"] > 0, lead
    frontier_collisions = sum(r["collided"] for r in rows if r["policy"] == "frontier")
    assert frontier_collisions <= 2, frontier_collisions  # of 18 episodes
    assert "| 2000000 |" in markdown(rows)


def test_a_training_seed_is_refused_for_testing():
    with pytest.raises(ValueError, match="training seed"):
        run_on_generated(["reflex"], [5], n_starts=1, sim="twin")
