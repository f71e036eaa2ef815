"""experiments/sim_to_sim: the comparison of a twin-trained and a pybullet-trained reproduction,
on copies of results/trained_in_pybullet's test files (nothing trained here)."""

import csv
import json
import shutil
from pathlib import Path

import pytest

from explore_kit.cli import main
from explore_kit.experiments.sim_to_sim import POLICIES, markdown, sim_to_sim

PYBULLET_TRAINED = Path(__file__).resolve().parent.parent / "results" / "trained_in_pybullet"
SEEDS = (0, 1, 2)


def _copy(out: Path, shift_m2: float = 0.0, train_sim: str = "twin", test_sim: str = "pybullet") -> Path:
    """A reproduction folder with the seeds' test files, every explored_m2 moved by shift_m2."""
    manifest = json.loads((PYBULLET_TRAINED / "manifest.json").read_text())
    manifest["config"]["env"]["sim"], manifest["test_sim"] = train_sim, test_sim
    out.mkdir(parents=True)
    (out / "manifest.json").write_text(json.dumps(manifest))
    for run in (f"{reward}_seed{s}" for reward in ("curiosity", "extrinsic") for s in SEEDS):
        shutil.copytree(PYBULLET_TRAINED / run / "tests", out / run / "tests")
        for path in (out / run / "tests").glob("*.csv"):
            rows = list(csv.DictReader(path.open()))
            for row in rows:
                row["explored_m2"] = str(float(row["explored_m2"]) + shift_m2)
            with path.open("w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=list(rows[0]))
                writer.writeheader()
                writer.writerows(rows)
    return out


def test_the_same_reproduction_twice_differs_by_nothing_and_decides_nothing(tmp_path):
    result = sim_to_sim(_copy(tmp_path / "a"), PYBULLET_TRAINED, SEEDS)
    assert len(result["rows"]) == 3 * len(POLICIES)
    assert all(r["diff_m2"] == 0.0 and not r["decided"] for r in result["rows"])
    assert not result["decided"] and "No difference is decided" in markdown(result)
    assert result["worlds"]["twin"]["train_sim"] == "twin"


def test_a_shift_larger_than_the_spread_is_decided_with_its_sign(tmp_path):
    result = sim_to_sim(_copy(tmp_path / "a", shift_m2=30.0), PYBULLET_TRAINED, SEEDS, maps=["map2"])
    for row in result["rows"]:
        assert row["diff_m2"] == pytest.approx(30.0)
        assert row["decided"] and row["diff_ci_low"] > 0
    assert result["decided"] and "Decided in 4 of 4 rows" in markdown(result)


def test_reproductions_tested_in_different_worlds_are_refused(tmp_path):
    with pytest.raises(ValueError, match="tested in different worlds"):
        sim_to_sim(_copy(tmp_path / "a", test_sim="twin"), PYBULLET_TRAINED, SEEDS)


def test_the_command_writes_the_table_and_names_a_folder_that_is_no_reproduction(tmp_path, capsys):
    twin = _copy(tmp_path / "a")
    assert main(["sim-to-sim", "--twin", str(twin), "--pybullet", str(PYBULLET_TRAINED),
                 "--seeds", "0-2", "--out", str(tmp_path / "out")]) == 0
    assert "| map2 | curiosity |" in (tmp_path / "out" / "sim_to_sim.md").read_text()
    assert main(["sim-to-sim", "--twin", str(tmp_path / "none"), "--pybullet", str(PYBULLET_TRAINED)]) == 2
    assert "holds no manifest.json" in capsys.readouterr().err
