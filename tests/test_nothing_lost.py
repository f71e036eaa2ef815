"""Nothing the user had is lost: a refused, failed or concurrent command leaves every existing
file as it was; --overwrite replaces a run only once the new one has something to show;
resume refuses logs that do not match the checkpoint; every bad input is one sentence."""

import shutil

import pytest

from explore_kit.cli import main
from explore_kit.store.run_folder import FolderLock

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
