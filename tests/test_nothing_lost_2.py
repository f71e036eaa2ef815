"""Nothing the user had is lost, part 2: recordings of killed and resumed runs, one run per
recording, a full disk for the replay memory."""

import errno
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from explore_kit.cli import main
from explore_kit.show.recording.reading import first_recording_entry, read_recording
from explore_kit.store import replay_file

QUICK = ["--quick", "--episodes", "4", "--reward", "extrinsic", "--seed", "1"]
RERUN = [str(Path(sys.executable).with_name("rerun"))]

# A train command that says "ready" once the recorder has logged episode HOLD_AT, then waits to
# be killed: the moment is the run's, not the clock's.
HELD = """
import sys, time
from explore_kit.show.recording.recorder import Recorder
hold_at, original = int(sys.argv[1]), Recorder.log_episode
def log_episode(self, row, root=""):
    original(self, row, root)
    if row["episode"] == hold_at:
        print("ready", flush=True)
        time.sleep(600)
Recorder.log_episode = log_episode
from explore_kit.cli import main
sys.exit(main(sys.argv[2:]))
"""


def held_train(hold_at: int, args: list[str], cwd: Path) -> subprocess.Popen:
    process = subprocess.Popen([sys.executable, "-c", HELD, str(hold_at), "train", *args],
                               cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline().strip()
    if line != "ready":
        process.kill()
        raise AssertionError(f"the held run ended before its moment: {process.communicate()[1]}")
    return process


def episodes_in(path) -> list[int]:
    """The episodes whose curves a recording holds, in order."""
    episodes = set()
    for chunk in read_recording(path).stream().to_chunks():
        if chunk.entity_path == "/curves/steps" and not chunk.is_static:
            episodes.update(chunk.to_record_batch().column("episode").to_pylist())
    return sorted(episodes)


def test_a_killed_run_s_recording_reads_back_and_its_resumed_segment_joins_it(tmp_path, capsys,
                                                                               monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = [*QUICK, "--out", "run", "--rrd", "t.rrd", "--record-every", "1"]
    process = held_train(1, args, tmp_path)
    process.kill()  # kill -9 at the end of episode 1
    process.wait(timeout=60)
    first = tmp_path / "t.rrd"
    assert episodes_in(first) == [0, 1]  # the last finished episode is in the file
    before = first.read_bytes()

    assert main(["train", *args, "--resume"]) == 0
    assert first.read_bytes() == before  # the episodes the user had stay where they were
    segment = tmp_path / "t-2.rrd"
    assert episodes_in(segment) == [2, 3]
    assert (first_recording_entry(segment).recording_id
            == first_recording_entry(first).recording_id)  # one recording, two files
    out = capsys.readouterr().out
    command = out.split("join them with: ")[1].split(").")[0]
    assert command == "rerun rrd merge t.rrd t-2.rrd -o t-joined.rrd"
    subprocess.run(RERUN + command.split()[1:], check=True, capture_output=True, cwd=tmp_path)
    joined = tmp_path / "t-joined.rrd"
    assert episodes_in(joined) == [0, 1, 2, 3]
    verify = subprocess.run(RERUN + ["rrd", "verify", str(joined)], capture_output=True, text=True)
    assert verify.returncode == 0, verify.stderr


def test_a_refused_resume_leaves_no_segment_and_says_nothing_of_one(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = [*QUICK, "--episodes", "2", "--out", "run", "--rrd", "t.rrd"]
    assert main(["train", *args]) == 0
    capsys.readouterr()
    assert main(["train", *args[:-4], "--seed", "2", *args[-4:], "--resume"]) == 2
    out, err = capsys.readouterr()
    assert "Cannot resume" in err and "recorded in" not in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "t.rrd"]


def test_two_runs_never_write_into_one_recording(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    process = held_train(0, [*QUICK, "--out", "a", "--rrd", "t.rrd"], tmp_path)
    try:
        before = (tmp_path / "t.rrd").read_bytes()
        assert main(["train", *QUICK, "--out", "b", "--rrd", "t.rrd"]) == 2
        err = capsys.readouterr().err
        assert err == (f"explore-kit train: Recording 't.rrd' is being written by process "
                       f"{process.pid} (explore-kit train {' '.join(QUICK)} --out a --rrd t.rrd): "
                       f"choose another --rrd, or wait for that run to end.\n")
        assert (tmp_path / "t.rrd").read_bytes() == before
        assert not (tmp_path / "b").exists()
    finally:
        process.kill()
        process.wait(timeout=60)
    assert main(["train", *QUICK, "--episodes", "1", "--out", "b", "--rrd", "t.rrd"]) == 0


def no_space(fd, offset, length):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and p.name != ".lock"}


def test_a_full_disk_for_a_new_replay_memory_is_one_sentence_and_keeps_the_old_run(
        tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ["train", *QUICK, "--episodes", "1", "--out", "run"]
    assert main(args) == 0
    kept = snapshot(tmp_path / "run")
    capsys.readouterr()
    monkeypatch.setattr(replay_file.os, "posix_fallocate", no_space, raising=False)
    assert main([*args, "--overwrite"]) == 2
    err = capsys.readouterr().err.rsplit("\r", 1)[-1].split("\n", 1)[1]  # after the progress bar
    free = shutil.disk_usage(tmp_path).free / 1e6
    assert err.startswith("explore-kit train: The disk holding 'run' is full: the replay memory "
                          "'replay.npy' needs ") and err.count("\n") == 1
    assert " MB and " in err and err.endswith("MB are free; free some space or choose another --out.\n")
    assert abs(float(err.split(" MB and ")[1].split(" MB")[0].replace(",", "")) - free) < 50
    assert snapshot(tmp_path / "run") == kept  # the complete run is back, nothing else left
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == sorted(kept)


def make_sparse(path: Path) -> None:
    """Rewrite `path` with the same bytes, its zero blocks as holes (what an older kit left)."""
    data, block = path.read_bytes(), 4096
    path.unlink()
    with open(path, "wb") as file:
        for start in range(0, len(data), block):
            chunk = data[start:start + block]
            if chunk.count(0) != len(chunk):
                file.seek(start)
                file.write(chunk)
        file.truncate(len(data))


def test_a_full_disk_on_resume_is_one_sentence_not_a_sigbus_and_changes_nothing(
        tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = [*QUICK, "--out", "run", "--rrd", "t.rrd"]
    process = held_train(0, args, tmp_path)
    process.kill()
    process.wait(timeout=60)
    replay = tmp_path / "run" / "replay.npy"
    make_sparse(replay)
    if os.stat(replay).st_blocks * 512 >= replay.stat().st_size:
        pytest.skip("this file system keeps no sparse files")
    kept = snapshot(tmp_path / "run")
    monkeypatch.setattr(replay_file.os, "posix_fallocate", no_space, raising=False)
    assert main(["train", *args, "--resume"]) == 2
    err = capsys.readouterr().err.split("\r")[-1]
    assert err.startswith("explore-kit train: The disk holding 'run' is full: the replay memory "
                          "'replay.npy' needs ") and err.count("\n") == 1
    assert snapshot(tmp_path / "run") == kept
    monkeypatch.undo()
    monkeypatch.chdir(tmp_path)
    assert main(["train", *args, "--resume"]) == 0  # room again: the run goes on
    assert np.loadtxt(tmp_path / "run" / "log.csv", delimiter=",", skiprows=1).shape[0] == 4


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04cut", b"\x80\x04not an npz", b"npz?"])
def test_damaged_coverage_curves_are_one_sentence_naming_the_file(tmp_path, content):
    from explore_kit.evaluate.protocol import load_results

    (tmp_path / "test.csv").write_text("episode,steps\n0,10\n")
    (tmp_path / "test.npz").write_bytes(content)
    with pytest.raises(ValueError) as caught:
        load_results(tmp_path / "test.csv")
    message = str(caught.value)
    assert message == (f"The coverage curves '{tmp_path / 'test.npz'}' are empty or damaged (not "
                       f"an .npz file of curve_m2 written by the kit): run the test that wrote "
                       f"them again.")
    assert "pickle" not in message


def test_curves_without_their_array_are_one_sentence_and_good_ones_load(tmp_path):
    from explore_kit.evaluate.protocol import load_results

    (tmp_path / "test.csv").write_text("episode,steps\n0,10\n")
    np.savez(tmp_path / "test.npz", other=np.zeros(3))
    with pytest.raises(ValueError, match="are empty or damaged"):
        load_results(tmp_path / "test.csv")
    np.savez(tmp_path / "test.npz", curve_m2=np.ones((1, 4)))
    rows, curves = load_results(tmp_path / "test.csv")
    assert len(rows) == 1 and curves.shape == (1, 4)
