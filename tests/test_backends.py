"""backends.run_tasks: the same reproduction on a local Ray as in the local process pool, and
the bad inputs of --backend ray (no ray, an address where nothing answers) stop before any run."""

import csv
import io
import json
import re
import socket
import sys
from dataclasses import replace

import pytest

from explore_kit import cli
from explore_kit.experiments.executors import ExecutorError as BackendError, check_executor as check_backend, run_tasks
from explore_kit.experiments.reproduce import reproduce

from test_reproduce import tiny

# What may differ between two reproductions of the same runs: times, the command line, and
# the checkout's commit (others may commit in this working tree between the two).
TIMED_JSON_KEYS = {"wall_s", "train_s", "train_and_test_s", "run_train_s_total", "invocations",
                   "command", "runs", "commit"}


def _without_wall(path):
    """A CSV's text with its wall_s column dropped; a JSON file without its times."""
    text = path.read_text()
    if path.suffix == ".csv":
        rows = list(csv.reader(io.StringIO(text)))
        keep = [i for i, name in enumerate(rows[0]) if name != "wall_s"] if rows else []
        out = io.StringIO()
        csv.writer(out, lineterminator="\n").writerows([[r[i] for i in keep] for r in rows])
        return out.getvalue()
    if path.suffix == ".json":
        def strip(value):
            if isinstance(value, dict):
                return {k: strip(v) for k, v in value.items() if k not in TIMED_JSON_KEYS}
            return [strip(v) for v in value] if isinstance(value, list) else value
        return json.dumps(strip(json.loads(text)), sort_keys=True)
    if path.suffix == ".md":  # study.md ends its table with the study's wall time
        return re.sub(r"wall time [\d.]+ s \(sweep [\d.]+ s\)", "wall time", text)
    return text


def _files(folder):
    return {p.relative_to(folder): p for p in sorted(folder.rglob("*")) if p.is_file()
            and p.name != ".lock"}


def _same_on_pool_and_ray(tmp_path, monkeypatch, call) -> dict:
    """call(out, backend) in the local pool, then on a local Ray; asserts both folders hold the
    same files, equal byte for byte but their times; returns the pool's {relative path: path}.
    The same relative out from two folders, so that the resume commands the runs store are the
    same too (Ray's local workers start in the caller's folder, as the pool's do)."""
    pytest.importorskip("ray")
    for side, backend in (("pool", "local"), ("ray", "ray")):
        (tmp_path / side).mkdir()
        monkeypatch.chdir(tmp_path / side)
        call("out", backend)
    pool, ray_out = tmp_path / "pool" / "out", tmp_path / "ray" / "out"
    files = _files(pool)
    assert set(_files(ray_out)) == set(files)
    for name, path in files.items():
        if path.suffix in (".csv", ".json", ".md"):
            assert _without_wall(ray_out / name) == _without_wall(path), name
        else:  # checkpoints, policies, curves, figures
            assert (ray_out / name).read_bytes() == path.read_bytes(), name
    return files


def test_two_runs_on_a_local_ray_equal_the_local_pool_byte_for_byte_but_wall_s(tmp_path, monkeypatch):
    files = _same_on_pool_and_ray(tmp_path, monkeypatch, lambda out, backend: reproduce(
        out, executor=backend, seeds=(0,), config=tiny(), jobs=2, progress=False, maps=("map2",),
        baselines=("spin",)))
    runs = {p.parts[0] for p in files if str(p).endswith("log.csv")}
    assert runs == {"curiosity_seed0", "extrinsic_seed0"} and len(files) > 20


def test_a_two_run_study_on_a_local_ray_equals_the_local_pool(tmp_path, monkeypatch):
    from explore_kit.experiments.study import quick_config, study

    files = _same_on_pool_and_ray(tmp_path, monkeypatch, lambda out, backend: study(
        out, executor=backend, arms=("extrinsic",), seeds=(0, 1), maps=("map2",), jobs=2,
        config=replace(quick_config(), episodes=2), baselines=("spin",)))
    runs = {p.parts[1] for p in files if str(p).endswith("log.csv")}
    assert runs == {"extrinsic_seed0", "extrinsic_seed1"}


def test_run_tasks_keeps_the_order_of_the_tasks():
    assert run_tasks([3, 1, 2], abs, jobs=1) == [3, 1, 2]
    assert run_tasks([-3, 1, -2], abs, jobs=2) == [3, 1, 2]


def _reproduce_cli(tmp_path, capsys, *extra):
    out = tmp_path / "rep"
    code = cli.main(["reproduce", "--quick", "--episodes", "1", "--seeds", "0", "--out", str(out),
                     "--no-rrd", *extra])
    err = capsys.readouterr().err.strip()
    return code, err, out


def test_ray_backend_without_ray_says_how_to_install_and_runs_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    code, err, out = _reproduce_cli(tmp_path, capsys, "--backend", "ray")
    assert code != 0 and not out.exists()
    assert err.count("\n") == 0 and 'pip install -e ".[ray]"' in err, err


def test_an_address_that_does_not_answer_names_what_was_tried_and_runs_nothing(tmp_path, capsys):
    pytest.importorskip("ray")
    with socket.socket() as s:  # a port nothing listens on once closed
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code, err, out = _reproduce_cli(tmp_path, capsys, "--backend", "ray", "--address", f"127.0.0.1:{port}")
    assert code != 0 and not out.exists()
    assert err.count("\n") == 0 and f"127.0.0.1:{port}" in err and "TCP" in err, err


def test_bad_backend_arguments_are_one_sentence():
    with pytest.raises(BackendError, match="pass it with --backend ray"):
        check_backend("local", "127.0.0.1:6379")
    with pytest.raises(BackendError, match="not host:port"):
        check_backend("ray", "nowhere")
    with pytest.raises(BackendError, match="unknown backend"):
        check_backend("slurm")
