"""Runs that survive faults: kills at random moments, a lock per folder, context checks."""

import os
import random
import signal
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest

from explore_kit.config import EnvConfig, quick
from explore_kit.world.maps import _maps_root
from explore_kit.store.logs import truncate_log
from explore_kit.store.lock import FolderInUseError, FolderLock
from explore_kit.store.run_folder import RunFolder
from explore_kit.learn.train import train

CLI = [sys.executable, "-m", "explore_kit.cli"]
RUN = ["train", "--quick", "--episodes", "12", "--reward", "curiosity", "--seed", "5"]


def rows(path: Path) -> int:
    """Complete rows in a log (0 if it is not there yet)."""
    try:
        return max(0, path.read_text().count("\n") - 1)
    except FileNotFoundError:
        return 0


def without_wall_time(path: Path) -> list[str]:
    return [line.rsplit(",", 1)[0] for line in path.read_text().splitlines()]


# `explore-kit train` that stops at a chosen moment of its run, says "ready" on stdout and waits
# there to be killed, so a test signals it at that moment however loaded the machine is.
# argv: EPISODE KIND K, then train's arguments. The moment follows the checkpoint of episode
# EPISODE - 1 (or the start, if the run starts there or later): "log" after the next log row is written, before its
# checkpoint; "replay" when the next checkpoint is on disk and replay.npy is not yet patched;
# "step" after the K-th transition stored (mid-episode).
HELD = """
import sys, time
from explore_kit.learn.learner import Learner
from explore_kit.learn.run import Run
from explore_kit.store import run_folder
episode, kind, k = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
armed, stored, checkpointing = False, [0], [False]
def start(cls, *args, _start=Run.start.__func__, **kwargs):
    global armed
    run = _start(cls, *args, **kwargs)
    armed = run.episode >= episode  # a resumed run may begin past EPISODE - 1
    return run
def hold():
    print("ready", flush=True)
    while True:
        time.sleep(60)
def log_episode(self, row, _log=run_folder.RunFolder.log_episode):
    _log(self, row)
    if armed and kind == "log":
        hold()
def save_checkpoint(self, state, buffer, added, _save=run_folder.RunFolder.save_checkpoint):
    global armed
    checkpointing[0] = armed
    _save(self, state, buffer, added)
    checkpointing[0] = False
    armed = armed or state["episode"] >= episode
def patch_replay_file(*args, _patch=run_folder.patch_replay_file):
    if checkpointing[0] and kind == "replay":
        hold()
    return _patch(*args)
def store(self, *args, _store=Learner.store, **kwargs):
    _store(self, *args, **kwargs)
    if armed and kind == "step":
        stored[0] += 1
        if stored[0] == k:
            hold()
Run.start = classmethod(start)
run_folder.RunFolder.log_episode = log_episode
run_folder.RunFolder.save_checkpoint = save_checkpoint
run_folder.patch_replay_file = patch_replay_file
Learner.store = store
from explore_kit.cli import main
sys.exit(main(sys.argv[4:]))
"""


def held_train(moment: tuple, args: list[str]) -> subprocess.Popen:
    """`explore-kit train ARGS` held at `moment` (EPISODE, KIND, K; see HELD), once it is there."""
    process = subprocess.Popen([sys.executable, "-c", HELD, *map(str, moment), *args],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if process.stdout.readline().strip() != "ready":
        process.kill()
        raise AssertionError(f"the run ended before {moment}: {process.communicate()[1]}")
    return process


def test_a_run_killed_five_times_and_resumed_ends_as_if_never_interrupted(tmp_path):
    """SIGKILL and SIGINT at random moments, five times in a row; each time the run goes on
    with --resume, and in the end its logs and policies are those of an uninterrupted run."""
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    subprocess.run(CLI + RUN + ["--out", str(whole)], check=True, capture_output=True)
    chance = random.Random(20261215)
    targets = sorted(chance.sample(range(1, 11), 5))
    kills = 0
    for attempt, target in enumerate(targets):
        args = RUN + ["--out", str(cut)] + (["--resume"] if attempt else [])
        # anywhere: mid-episode, between a log row and its checkpoint, mid-checkpoint
        moment = (target, chance.choice(["step", "log", "replay"]), chance.randint(1, 20))
        process = held_train(moment, args)
        process.send_signal(signal.SIGKILL if attempt % 2 == 0 else signal.SIGINT)
        kills += 1
        process.communicate()  # it ends: killed, or Ctrl-C's resume hint
    assert kills == 5
    resumed = subprocess.run(CLI + RUN + ["--out", str(cut), "--resume"], capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert without_wall_time(cut / "log.csv") == without_wall_time(whole / "log.csv")
    assert without_wall_time(cut / "validation.csv") == without_wall_time(whole / "validation.csv")
    for name in ("best.pt", "best_paper.pt", "last.pt"):
        assert (cut / name).read_bytes() == (whole / name).read_bytes(), name
    assert sorted(p.name for p in cut.iterdir()) == sorted(p.name for p in whole.iterdir())


def test_ctrl_c_prints_a_resume_command_that_works_when_pasted(tmp_path):
    out = tmp_path / "run"
    process = held_train((2, "step", 5), RUN + ["--out", str(out)])  # in episode 2
    process.send_signal(signal.SIGINT)
    stdout, _ = process.communicate()
    command = stdout.split("Resume with: ")[1].strip()
    assert command.startswith("explore-kit train --quick --episodes 12") and command.endswith("--resume")
    words = command.split()[1:]
    resumed = subprocess.run(CLI + words, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert rows(out / "log.csv") == 12


def tiny(episodes=3):
    return replace(quick(), episodes=episodes, validation_every=2, validation_starts=1,
                   env=EnvConfig(max_steps=30))


def holder(folder: Path) -> subprocess.Popen:
    """Another process that takes the folder's lock and keeps it until killed."""
    code = (f"import sys, time; from explore_kit.store.lock import FolderLock; "
            f"lock = FolderLock({str(folder)!r}); lock.acquire('a test'); print('locked', flush=True); "
            f"time.sleep(60)")
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == "locked"
    return process


def test_a_locked_folder_is_refused_naming_the_pid_and_a_dead_holders_lock_is_taken(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    process = holder(out)
    for kwargs in ({}, {"overwrite": True}, {"resume": True}):
        with pytest.raises(FolderInUseError, match=f"in use by process {process.pid}"):
            train(tiny(), out_dir=out, progress=False, **kwargs)
    assert sorted(p.name for p in out.iterdir()) == [".lock"]  # nothing written
    process.kill()
    process.wait()
    train(tiny(), out_dir=out, progress=False)  # the lock of a process that is gone is stale
    assert not (out / ".lock").exists()  # released on exit


def test_the_lock_is_one_per_folder_within_a_process_too(tmp_path):
    first = FolderLock(tmp_path)
    first.acquire()
    process = subprocess.run([sys.executable, "-m", "explore_kit.cli", "reproduce", "--quick",
                              "--out", str(tmp_path)], capture_output=True, text=True)
    assert process.returncode == 2
    assert f"in use by process {os.getpid()}" in process.stderr
    first.release()


def test_overwrite_empties_the_folder_first_and_refuses_a_folder_that_is_not_a_run(tmp_path):
    out = tmp_path / "run"
    train(tiny(4), seed=0, out_dir=out, progress=False)
    assert (out / "last.pt").exists()
    with pytest.raises(KeyboardInterrupt):
        train(tiny(4), seed=1, out_dir=out, progress=False, overwrite=True,
              recorder=CtrlCAt(episode=1), record_every=1)
    assert not (out / "last.pt").exists()  # the old run's policy does not stay beside the new log
    assert [line.split(",")[0] for line in (out / "log.csv").read_text().splitlines()] == ["episode", "0"]
    stranger = tmp_path / "notes"
    stranger.mkdir()
    (stranger / "thesis.tex").write_text("keep me")
    with pytest.raises(ValueError, match="Refusing to empty .* 'thesis.tex', which no run writes"):
        train(tiny(), out_dir=stranger, progress=False, overwrite=True)
    assert (stranger / "thesis.tex").read_text() == "keep me"


class CtrlCAt:
    """A stand-in recorder that raises KeyboardInterrupt at step 2 of an episode."""

    def __init__(self, episode):
        self.episode = episode

    def log_map(self, occ_map, root=""):
        pass

    def set_lidar(self, beam_angles_rad, max_range_m):
        pass

    def log_step(self, *, episode, step, **data):
        if (episode, step) == (self.episode, 2):
            raise KeyboardInterrupt

    def log_episode(self, row, root=""):
        pass


@pytest.mark.parametrize("change, message", [
    ({"map": "map2"}, "its map: 'map1' in the run, 'map2' now"),
    ({"seed": 8}, "its seed: 7 in the run, 8 now"),
    ({"reward": "curiosity"}, "its reward: 'extrinsic' in the run, 'curiosity' now"),
    ({"config": tiny(5)}, "its config.episodes: 3 in the run, 5 now"),
])
def test_resume_refuses_another_map_seed_reward_or_config_naming_it(tmp_path, change, message):
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        train(tiny(), seed=7, out_dir=out, progress=False, recorder=CtrlCAt(episode=1), record_every=1)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    kwargs = {"config": tiny(), "map": "map1", "seed": 7, "reward": "extrinsic", **change}
    maps_before = sorted(p.name for p in _maps_root().iterdir())
    with pytest.raises(ValueError, match=f"Cannot resume the run in .*: {message}"):
        train(out_dir=out, progress=False, resume=True, **kwargs)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing changed
    assert sorted(p.name for p in _maps_root().iterdir()) == maps_before  # no start set made either


def test_resume_of_a_complete_run_or_an_empty_folder_says_so(tmp_path):
    out = tmp_path / "run"
    train(tiny(), out_dir=out, progress=False)
    with pytest.raises(ValueError, match="is complete: nothing to resume"):
        train(tiny(), out_dir=out, progress=False, resume=True)
    with pytest.raises(ValueError, match="holds no run .*drop --resume to start one"):
        train(tiny(), out_dir=tmp_path / "empty", progress=False, resume=True)


def test_a_corrupt_checkpoint_is_one_sentence(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        train(tiny(), out_dir=out, progress=False, recorder=CtrlCAt(episode=2), record_every=1)
    (out / "checkpoint.pt").write_bytes(b"half a checkpoint")
    with pytest.raises(ValueError, match="checkpoint.pt' is corrupt .*pass --overwrite"):
        train(tiny(), out_dir=out, progress=False, resume=True)


def test_a_torn_last_row_and_rows_past_the_checkpoint_are_dropped(tmp_path):
    log = tmp_path / "log.csv"
    log.write_text("episode,steps\n0,10\n1,12\n2,9\n3,1")  # row 3 torn, row 2 past the checkpoint
    truncate_log(log, 2)
    assert log.read_text() == "episode,steps\n0,10\n1,12\n"


def test_resume_with_the_same_rrd_records_beside_it_and_keeps_the_old_file(tmp_path, capsys):
    from explore_kit.cli import main

    out, rrd = tmp_path / "run", tmp_path / "train.rrd"
    with pytest.raises(KeyboardInterrupt):  # the call `train --quick --episodes 3`, cut
        train(replace(quick(), episodes=3), out_dir=out, progress=False,
              recorder=CtrlCAt(episode=1), record_every=1)
    assert main(["train", "--quick", "--episodes", "2", "--out", str(tmp_path / "other"),
                 "--rrd", str(rrd)]) == 0
    before = rrd.read_bytes()
    assert main(["train", "--quick", "--episodes", "3", "--out", str(out), "--rrd", str(rrd),
                 "--resume"]) == 0
    assert rrd.read_bytes() == before
    assert (tmp_path / "train-2.rrd").stat().st_size > 0
    assert f"the rest is recorded in {tmp_path / 'train-2.rrd'}" in capsys.readouterr().out


def test_a_folder_that_cannot_be_written_is_one_sentence(tmp_path, capsys):
    from explore_kit.cli import main

    if os.geteuid() == 0:  # root writes to read-only folders, but not into /sys
        out, reason = Path("/sys/explore_kit_test/run"), "Operation not permitted"
    else:
        (tmp_path / "ro").mkdir(mode=0o500)
        out, reason = tmp_path / "ro" / "run", "Permission denied"
    assert main(["train", "--quick", "--episodes", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"explore-kit train: {reason}: '") and err.count("\n") == 1


def test_run_folder_refuses_overwrite_with_resume():
    with pytest.raises(ValueError, match="either overwrite or resume"):
        RunFolder("x", overwrite=True, resume=True)


def test_a_write_cut_by_a_kill_leaves_no_temporary_file_after_resume(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        train(tiny(), out_dir=out, progress=False, recorder=CtrlCAt(episode=1), record_every=1)
    left = out / ".checkpoint.pt.99999.tmp"  # what kill -9 in the middle of a write leaves
    left.write_bytes(b"half")
    train(tiny(), out_dir=out, progress=False, resume=True)
    assert not left.exists()
    assert not any(p.name.endswith(".tmp") for p in out.iterdir())
