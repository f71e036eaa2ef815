"""The command line: each bad input is one clear sentence and exit code 2, nothing overwritten."""

import errno
import os
import pathlib

import pytest

from explore_kit.cli import build_parser, main
from explore_kit.cli_arguments import seeds as _seeds


def run(args, capsys):
    code = main(args)
    return code, capsys.readouterr()


@pytest.mark.parametrize("args, words", [
    (["train", "--reward", "novelty", "--out", "X"], "invalid choice: 'novelty'"),
    (["train", "--episodes", "0", "--out", "X"], "must be at least 1"),
    (["evaluate", "--policy", "p.pt", "--episodes", "-3"], "must be at least 1"),
    (["reproduce", "--seeds", "a,b"], "expected seeds like 0,1,2 or 0-9"),
    # Seeds in [0, 2**32 - 1] on every command; each reproduce seed once.
    (["evaluate", "--policy", "p.pt", "--seed", "-1"],
     "argument --seed: a seed must be between 0 and 4294967295 (2**32 - 1), got -1"),
    (["evaluate", "--policy", "p.pt", "--seed", str(2**64)], "got 18446744073709551616"),
    (["train", "--out", "X", "--seed", str(2**32)], "got 4294967296"),
    (["baseline", "--seed", "-5"], "a seed must be between 0 and 4294967295"),
    (["demo", "--seed", "1.5"], "argument --seed: expected a seed (a whole number), got '1.5'"),
    (["reproduce", "--seeds", "0,0"], "seed 0 is given twice in '0,0': each seed is one run"),
    (["reproduce", "--seeds", "0-3,2"], "seed 2 is given twice in '0-3,2'"),
    (["reproduce", "--seeds", "9-0"], "the seed range '9-0' runs backwards: write 0-9"),
    (["reproduce", "--seeds", "1,4294967296"],
     "a seed must be between 0 and 4294967295 (2**32 - 1), got 4294967296 in '1,4294967296'"),
    (["reproduce", "--seeds", "0-4294967295"], "at most 1000 seeds"),
    (["train", "--out", "X", "--record-every", "-1"],
     "argument --record-every: must be 0 (never) or more, got -1"),
])
def test_argument_errors(args, words, capsys):
    with pytest.raises(SystemExit) as stop:
        main(args)
    assert stop.value.code == 2
    assert words in capsys.readouterr().err


def test_unknown_map_missing_and_corrupt_policy(tmp_path, capsys):
    code, out = run(["train", "--quick", "--map", "map7", "--out", str(tmp_path / "r")], capsys)
    assert code == 2 and "No map named 'map7'" in out.err
    code, out = run(["evaluate", "--policy", str(tmp_path / "none.pt")], capsys)
    assert code == 2 and "none.pt" in out.err
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"garbage")
    code, out = run(["evaluate", "--policy", str(bad)], capsys)
    assert code == 2 and "bad.pt" in out.err and out.err.count("\n") == 1


def test_existing_run_and_bad_recording_path_are_refused_before_training(tmp_path, capsys):
    out_dir = tmp_path / "run"
    code, _ = run(["train", "--quick", "--episodes", "2", "--out", str(out_dir)], capsys)
    assert code == 0
    log = (out_dir / "log.csv").read_text()
    code, out = run(["train", "--quick", "--episodes", "2", "--out", str(out_dir)], capsys)
    assert code == 2 and "already holds a complete run" in out.err
    assert (out_dir / "log.csv").read_text() == log
    fresh = tmp_path / "fresh"
    code, out = run(["train", "--quick", "--episodes", "2", "--out", str(fresh),
                     "--rrd", str(tmp_path / "no" / "such" / "dir" / "x.rrd")], capsys)
    assert code != 0 and not fresh.exists()  # refused before any training


def test_reproduce_records_both_policies_with_the_side_by_side_layout(tmp_path, capsys):
    from explore_kit.show.recording import recording_properties, roots_in

    out = tmp_path / "rep"
    code, printed = run(["reproduce", "--quick", "--seeds", "0", "--episodes", "2", "--jobs", "1",
                         "--maps", "map2", "--baselines", "spin", "--out", str(out)], capsys)
    assert code == 0 and "rerun " in printed.out
    rrd = out / "test_map2.rrd"
    assert {"curiosity", "extrinsic"} <= set(roots_in(rrd))
    properties = recording_properties(rrd)
    assert properties["reward"] == "both" and "blueprint" not in properties  # a layout, not a property


def test_good_seeds_and_record_every_still_parse():
    assert _seeds("0-9") == list(range(10)) and _seeds("0, 2-4") == [0, 2, 3, 4]
    assert _seeds("5-") == [5] and _seeds("4294967295") == [2**32 - 1]
    parser = build_parser()
    args = parser.parse_args(["train", "--out", "X", "--seed", str(2**32 - 1), "--record-every", "0"])
    assert args.seed == 2**32 - 1 and args.record_every == 0  # 0: no per-step data, as train() says
    assert parser.parse_args(["reproduce"]).seeds == list(range(10))
    assert parser.parse_args(["train", "--out", "X"]).record_every == 50


def one_sentence(out) -> str:
    assert out.err.count("\n") == 1 and "Traceback" not in out.err
    return out.err.strip()


def test_an_out_folder_that_cannot_be_written_is_one_sentence(tmp_path, capsys, monkeypatch):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    if os.geteuid() == 0:  # root writes anyway: fail as the OS would for anyone else
        def mkdir(self, *args, **kwargs):
            raise PermissionError(errno.EACCES, "Permission denied", str(self))
        monkeypatch.setattr(pathlib.Path, "mkdir", mkdir)
    try:
        code, out = run(["train", "--quick", "--episodes", "1", "--out", str(locked / "run")], capsys)
    finally:
        locked.chmod(0o700)
    assert code == 2
    assert one_sentence(out) == f"explore-kit train: Permission denied: '{locked / 'run'}'."


def test_an_out_path_below_a_file_is_one_sentence(tmp_path, capsys):
    (tmp_path / "file").write_text("not a folder")
    out_dir = tmp_path / "file" / "run"
    code, out = run(["train", "--quick", "--episodes", "1", "--out", str(out_dir)], capsys)
    assert code == 2 and one_sentence(out).startswith("explore-kit train: ")
    assert str(tmp_path / "file") in out.err


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_a_full_disk_is_one_sentence_naming_the_file_and_keeps_the_old_one(tmp_path, capsys):
    import os

    out_dir = tmp_path / "run"
    out_dir.mkdir()
    # Files are written to a temporary name first: make that one /dev/full, where every write
    # fails with ENOSPC, as on a full disk.
    (out_dir / f".config.json.{os.getpid()}.tmp").symlink_to("/dev/full")
    code, out = run(["train", "--quick", "--episodes", "1", "--out", str(out_dir)], capsys)
    assert code == 2
    assert one_sentence(out) == (f"explore-kit train: No space left on device; the previous file "
                                 f"is kept: '{out_dir / 'config.json'}'.")
    assert sorted(p.name for p in out_dir.iterdir()) == []  # nothing half-written is left


def test_an_os_error_naming_its_file_is_reported_with_it(capsys, monkeypatch):
    import explore_kit.learn.train

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", "runs/x/best.pt")

    monkeypatch.setattr(explore_kit.learn.train, "train", full)
    code, out = run(["train", "--quick", "--out", "runs/x"], capsys)
    assert code == 2
    assert one_sentence(out) == "explore-kit train: No space left on device: 'runs/x/best.pt'."
