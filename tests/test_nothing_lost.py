"""Nothing the user had is lost: a refused, failed or concurrent command leaves every existing
file as it was; --overwrite replaces a run only once the new one has something to show;
resume refuses logs that do not match the checkpoint; every bad input is one sentence."""

import shutil

import pytest

from explore_kit.cli import main
from explore_kit.store.lock import FolderLock
from test_run_folder import CtrlCAt  # a recorder that presses Ctrl-C at a chosen step

QUICK = ["--quick", "--episodes", "1"]


def run(args, capsys):
    code = main(args)
    return code, capsys.readouterr()


@pytest.fixture(scope="module")
def complete_run(tmp_path_factory):
    """A complete one-episode run (copied by each test that changes it)."""
    folder = tmp_path_factory.mktemp("complete") / "done"
    assert main(["train", *QUICK, "--out", str(folder)]) == 0
    return folder


@pytest.fixture
def done(complete_run, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shutil.copytree(complete_run, tmp_path / "done")
    return tmp_path / "done"


def files(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


# --- 1. a refused command never touches an existing recording ---------------------------------

OLD_RECORDING = b"an earlier recording the user keeps" * 1000


@pytest.mark.parametrize("args", [
    ["train", *QUICK, "--out", "done", "--rrd", "old.rrd"],                     # complete run
    ["train", *QUICK, "--out", "done", "--map", "nosuch", "--rrd", "old.rrd"],
    ["train", *QUICK, "--out", "fresh", "--map", "nosuch", "--rrd", "old.rrd"],
    ["evaluate", "--policy", "/nonexistent.pt", "--rrd", "old.rrd"],
    ["evaluate", "--policy", "done/best.pt", "--map", "nosuch", "--rrd", "old.rrd"],
])
def test_a_refused_command_leaves_an_existing_recording_as_it_was(done, args, capsys):
    (done.parent / "old.rrd").write_bytes(OLD_RECORDING)
    code, out = run(args, capsys)
    assert code == 2, out
    assert "Traceback" not in out.err
    assert (done.parent / "old.rrd").read_bytes() == OLD_RECORDING


def test_a_run_refused_by_the_lock_leaves_the_running_one_s_recording(done, capsys):
    """Run A holds the folder and records to r.rrd; B, with the same --out and --rrd, is
    refused by the lock and writes nothing into A's recording."""
    (done.parent / "r.rrd").write_bytes(OLD_RECORDING)
    lock = FolderLock(done.parent / "busy")
    (done.parent / "busy").mkdir()
    lock.acquire("run A")
    try:
        code, out = run(["train", *QUICK, "--out", "busy", "--rrd", "r.rrd"], capsys)
    finally:
        lock.release()
    assert code == 2 and "is in use by process" in out.err
    assert (done.parent / "r.rrd").read_bytes() == OLD_RECORDING
    assert sorted(p.name for p in (done.parent / "busy").iterdir()) == []


# --- 2. --overwrite validates first and keeps the old run until the new one has a checkpoint --


def tiny(episodes=2):
    from dataclasses import replace

    from explore_kit.config import EnvConfig, quick

    return replace(quick(), episodes=episodes, validation_every=2, validation_starts=1,
                   env=EnvConfig(max_steps=30))


def test_overwrite_with_a_bad_map_keeps_the_complete_run(done, capsys):
    before = files(done)
    code, out = run(["train", *QUICK, "--overwrite", "--map", "nosuch", "--out", "done"], capsys)
    assert code == 2 and "No map named 'nosuch'" in out.err
    assert files(done) == before


def test_overwrite_cut_before_its_first_checkpoint_puts_the_old_run_back(done):
    from explore_kit.learn.train import train

    before = files(done)
    with pytest.raises(KeyboardInterrupt):
        train(tiny(), seed=3, out_dir=done, progress=False, overwrite=True,
              recorder=CtrlCAt(episode=0), record_every=1)
    assert files(done) == before
    assert sorted(p.name for p in done.iterdir() if p.name.startswith(".")) == []


def test_overwrite_killed_before_its_first_checkpoint_gets_the_old_run_back_at_the_next_open(done):
    """kill -9 between the move aside and the first checkpoint: the next open restores."""
    from explore_kit.store.run_folder import RunFolder

    before = files(done)
    folder = RunFolder(done, overwrite=True)
    folder.open({"map": "map1", "reward": "extrinsic", "seed": 9, "config": {}})
    folder.lock.release()  # as if killed: no abandon, the old run is still aside
    assert (done / ".replaced" / "last.pt").exists() and not (done / "last.pt").exists()
    code = main(["train", *QUICK, "--out", str(done)])
    assert code == 2  # the complete run is back, and refused as such
    assert files(done) == before


def test_overwrite_removes_the_old_run_once_the_new_one_has_a_checkpoint(done):
    from explore_kit.learn.train import train

    with pytest.raises(KeyboardInterrupt):
        train(tiny(), seed=3, out_dir=done, progress=False, overwrite=True,
              recorder=CtrlCAt(episode=1), record_every=1)
    names = sorted(p.name for p in done.iterdir())
    assert "last.pt" not in names and ".replaced" not in names and "checkpoint.pt" in names


# --- 3. a refused run leaves nothing behind ---------------------------------------------------


@pytest.mark.parametrize("bad", [["--map", "nosuch"], ["--map", "missing.yaml"]])
def test_a_refused_new_run_leaves_nothing_and_the_corrected_command_runs(done, bad, capsys):
    code, out = run(["train", *QUICK, "--out", "fresh", *bad], capsys)
    assert code == 2, out
    assert not (done.parent / "fresh").exists()
    (done.parent / "empty").mkdir()
    code, out = run(["train", *QUICK, "--out", "empty", *bad], capsys)
    assert code == 2 and sorted((done.parent / "empty").iterdir()) == []
    code, out = run(["train", *QUICK, "--out", "empty"], capsys)
    assert code == 0, out.err


def test_a_new_run_cut_in_its_first_episode_leaves_the_folder_as_it_was(tmp_path, capsys):
    from explore_kit.learn.train import train

    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        train(tiny(), out_dir=out, progress=False, recorder=CtrlCAt(episode=0), record_every=1)
    assert not out.exists()
    assert "nothing of this run is kept" in capsys.readouterr().out


# --- 4. reproduce and study check every map, baseline and option before the first episode ----

TINY_REPRODUCE = ["reproduce", *QUICK, "--seeds", "0", "--no-rrd", "--jobs", "1", "--out", "rep"]
TINY_STUDY = ["study", "--quick", "--episodes", "2", "--seeds", "0,1", "--jobs", "1",
              "--out", "stu"]


@pytest.mark.parametrize("args, words", [
    (TINY_REPRODUCE + ["--maps", "map2,nosuch", "--baselines", "none"], "No map named 'nosuch'"),
    (TINY_REPRODUCE + ["--maps", "map2", "--baselines", "random,bogus"], "Unknown baseline 'bogus'"),
    (TINY_REPRODUCE + ["--maps", "missing.yaml"], "missing.yaml"),
    (TINY_STUDY + ["--maps", "nosuch"], "No map named 'nosuch'"),
    (TINY_STUDY + ["--baselines", "bogus"], "Unknown baseline 'bogus'"),
    (["study", "--quick", "--episodes", "1", "--seeds", "0,1", "--jobs", "1", "--out", "stu"],
     "give at least 2 episodes, got 1"),
])
def test_reproduce_and_study_refuse_a_bad_input_before_training_anything(tmp_path, monkeypatch,
                                                                         capsys, args, words):
    monkeypatch.chdir(tmp_path)
    code, out = run(args, capsys)
    assert code == 2, out
    assert words in out.err and "Traceback" not in out.err
    assert sorted(tmp_path.iterdir()) == []  # nothing trained, nothing written


# --- 5. resume checks the logs and the map's content against the checkpoint ------------------


@pytest.fixture(scope="module")
def cut_run(tmp_path_factory):
    """A run of 6 episodes cut by Ctrl-C in episode 4, on a copy of Map-1 (m.yaml, a path
    relative to the folder the test works in)."""
    from explore_kit.learn.train import train

    base = tmp_path_factory.mktemp("cut")
    shutil.copy("maps/map1.yaml", base / "m.yaml")
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(base)
        with pytest.raises(KeyboardInterrupt):
            train(tiny(6), map="m.yaml", out_dir="run", progress=False,
                  recorder=CtrlCAt(episode=4), record_every=1)
    return base


@pytest.fixture
def cut(cut_run, tmp_path, monkeypatch):
    shutil.copytree(cut_run, tmp_path / "c")
    monkeypatch.chdir(tmp_path / "c")
    return tmp_path / "c"


def resume(cut):
    from explore_kit.learn.train import train

    return train(tiny(6), map="m.yaml", out_dir="run", progress=False, resume=True)


def keep_lines(path, count):
    path.write_text("".join(path.read_text().splitlines(keepends=True)[:count]))


@pytest.mark.parametrize("damage, words", [
    (lambda run: keep_lines(run / "log.csv", 3), "log.csv' holds 2 rows (episodes 0 to 1) of "
                                                "episodes before 4, but the checkpoint in"),
    (lambda run: (run / "log.csv").write_text(""), "log.csv' does not start with its header"),
    (lambda run: (run / "log.csv").unlink(), "log.csv' is missing, but the checkpoint"),
    (lambda run: keep_lines(run / "validation.csv", 2), "validation.csv' holds 1 rows"),
    (lambda run: (run / "log.csv").write_text(
        "".join((run / "log.csv").read_text().splitlines(keepends=True)[1:])),
     "does not start with its header"),
])
def test_resume_refuses_logs_that_do_not_match_the_checkpoint_naming_the_file(cut, damage, words):
    damage(cut / "run")
    before = files(cut / "run")
    with pytest.raises(ValueError, match="pass --overwrite") as refused:
        resume(cut)
    assert words in str(refused.value)
    assert files(cut / "run") == before


def test_resume_refuses_a_map_edited_after_the_kill(cut):
    text = (cut / "m.yaml").read_text()
    (cut / "m.yaml").write_text(text.replace("start: [1.125, 4.0,", "start: [1.375, 4.0,"))
    with pytest.raises(ValueError, match=r"map 'm.yaml' was changed since the run began"):
        resume(cut)


def test_a_run_folder_written_before_map_digests_still_resumes(cut):
    import json

    config = cut / "run" / "config.json"
    saved = json.loads(config.read_text())
    del saved["map_digest"]
    config.write_text(json.dumps(saved, indent=2))
    rows = resume(cut)
    assert [row["episode"] for row in rows] == [4, 5]
    assert len((cut / "run" / "log.csv").read_text().splitlines()) == 7


def test_each_checkpoint_fsyncs_the_logs_it_counts(tmp_path, monkeypatch):
    import os

    from explore_kit.learn.train import train

    synced = []
    real = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (synced.append(os.readlink(f"/proc/self/fd/{fd}")),
                                                 real(fd))[1])
    train(tiny(2), out_dir=tmp_path / "run", progress=False)
    assert sum(name.endswith("/log.csv") for name in synced) == 2
    assert sum(name.endswith("/validation.csv") for name in synced) == 2


# --- 6. one sentence naming the file or argument, never a traceback or unsafe advice ---------


@pytest.mark.parametrize("content", [b"", b"\x00" * 1000, b"\x93NUMPY\x01\x00v\x00{'descr': '|O', "
                                     b"'fortran_order': False, 'shape': (3,), }"])
def test_a_damaged_replay_memory_is_one_sentence_naming_it(cut, content):
    """ValueError, which the CLI prints as its one line and exit code 2."""
    (cut / "run" / "replay.npy").write_bytes(content)
    with pytest.raises(ValueError) as refused:
        resume(cut)
    assert str(refused.value) == ("The replay memory 'run/replay.npy' is empty or damaged (not "
                                  "a NumPy array file this run wrote): pass --overwrite to start "
                                  "again.")


@pytest.mark.parametrize("option", ["--episodes", "--record-every"])
def test_a_huge_count_is_refused_naming_the_option(option, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stop:
        main(["train", "--quick", "--out", "x", option, str(2**63)])
    assert stop.value.code == 2
    assert f"argument {option}: must be at most 1,000,000,000, got {2**63}" in capsys.readouterr().err
    assert sorted(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, words", [
    (["compare", "--policies", ""], "--policies names no policy"),
    (["compare", "--policies", "random", "--maps", ""], "--maps names no map"),
])
def test_compare_with_nothing_to_compare_says_which_option(args, words, capsys):
    code, out = run(args, capsys)
    assert code == 2 and words in out.err and "processes" not in out.err


@pytest.mark.parametrize("negate", ['"0"', "'1'", "yes_please", "2"])
def test_a_ros_map_s_negate_must_be_0_or_1(tmp_path, negate):
    import numpy as np
    from PIL import Image

    from explore_kit.world.maps import load_map

    Image.fromarray(np.array([[0, 254, 205]], dtype=np.uint8)).save(tmp_path / "m.pgm")
    (tmp_path / "m.yaml").write_text(f"image: m.pgm\nresolution: 0.1\nnegate: {negate}\n")
    with pytest.raises(ValueError, match=r"Map file '.*m.yaml': negate must be 0 or 1"):
        load_map(tmp_path / "m.yaml")
    (tmp_path / "m.yaml").write_text("image: m.pgm\nresolution: 0.1\nnegate: false\n")
    assert load_map(tmp_path / "m.yaml").occupied.tolist() == [[True, False, True]]
