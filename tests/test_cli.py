"""The command line: each bad input is one clear sentence and exit code 2, nothing overwritten."""

import pytest

from explore_kit.cli import main


def run(args, capsys):
    code = main(args)
    return code, capsys.readouterr()


@pytest.mark.parametrize("args, words", [
    (["train", "--reward", "novelty", "--out", "X"], "invalid choice: 'novelty'"),
    (["train", "--episodes", "0", "--out", "X"], "must be at least 1"),
    (["evaluate", "--policy", "p.pt", "--episodes", "-3"], "must be at least 1"),
    (["reproduce", "--seeds", "a,b"], "expected seeds like 0,1,2 or 0-9"),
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
    assert code == 2 and "already holds a run" in out.err
    assert (out_dir / "log.csv").read_text() == log
    fresh = tmp_path / "fresh"
    code, out = run(["train", "--quick", "--episodes", "2", "--out", str(fresh),
                     "--rrd", str(tmp_path / "no" / "such" / "dir" / "x.rrd")], capsys)
    assert code != 0 and not fresh.exists()  # refused before any training


def test_reproduce_records_both_policies_with_the_side_by_side_layout(tmp_path, capsys):
    from explore_kit.recording import recording_properties, roots_in

    out = tmp_path / "rep"
    code, printed = run(["reproduce", "--quick", "--seeds", "0", "--episodes", "2", "--jobs", "1",
                         "--maps", "map2", "--baselines", "spin", "--out", str(out)], capsys)
    assert code == 0 and "rerun " in printed.out
    rrd = out / "test_map2.rrd"
    assert {"curiosity", "extrinsic"} <= set(roots_in(rrd))
    properties = recording_properties(rrd)
    assert properties["reward"] == "both" and "blueprint" not in properties  # a layout, not a property
