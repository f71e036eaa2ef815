"""Where a batch of independent runs executes (the executor): a process pool here, or Ray.

(Not to be confused with `AgentConfig.backend`, torch or fast: how a network computes.)

`run_tasks(tasks, fn, executor, address, jobs)` returns `[fn(t) for t in tasks]`, in order,
run in parallel:

- ``"local"`` (the default): a spawn process pool, one process per core (`jobs`), each task
  on its own (chunksize 1); ``jobs=1`` runs them one after the other in this process.
- ``"ray"``: each task is a Ray task that asks for one CPU. Without `address`, on a Ray
  started here for this call (`jobs` CPUs, no dashboard, a small object store) and shut down
  after it; with `address` (``host:port`` of a head node's GCS, ``ray://host:port`` for Ray
  Client, or ``auto``), on that cluster. Ray is the optional extra ``explore_kit[ray]``.

`fn` must be a module-level function of an importable module, and each task must be
picklable: Ray's workers import `fn` by name, so they must import explore_kit from the same
code as this process. Before any task runs, one Ray task returns the fingerprint of the
explore_kit sources its worker imports (`code_fingerprint`); a different one stops the call
with a sentence, so a cluster node with another checkout cannot train a run. Training is
deterministic per seed, so a run's logs and checkpoints are the same whichever worker or
machine runs it; the tasks write their files themselves, so on a cluster the output folder
must be a path that every node sees (a shared file system mounted at the same place).

Bad input fails before any task starts, with one sentence (`ExecutorError`, a ValueError):
``ray`` not installed, or an address where nothing answers.
"""

from __future__ import annotations

import hashlib
import multiprocessing as mp
import os
import socket
from pathlib import Path

import explore_kit
from explore_kit.config import default_jobs
from explore_kit.world import maps

EXECUTORS = ("local", "ray")
INSTALL_RAY = 'pip install -e ".[ray]"'
"""How to install the ray extra into the kit's checkout (the Makefile's setup does it)."""
RAY_OBJECT_STORE_BYTES = 80 * 1024 ** 2
"""A local Ray's object store: tasks pass only configs and paths, so Ray's minimum is plenty."""
PROBE_TIMEOUT_S = 5.0
"""How long to wait for a TCP answer from a Ray address before saying nothing answered."""


class ExecutorError(ValueError):
    """An executor that cannot run here: the message says how to install it or what was tried."""


def check_executor(executor: str = "local", address: str | None = None) -> None:
    """Raise ExecutorError, before anything runs, if `executor` cannot run with `address`:
    an unknown name, an address without ray, ray not installed, or no answer at `address`."""
    # The messages name --backend, the flag's first name, which still works beside --executor.
    if executor not in EXECUTORS:
        raise ExecutorError(f"unknown backend '{executor}' for --executor (or --backend): choose one of "
                            f"{', '.join(EXECUTORS)}.")
    if executor == "local":
        if address is not None:
            raise ExecutorError("--address is the address of a Ray cluster: pass it with --backend ray "
                                "(or --executor ray).")
        return
    if address is not None and address != "auto":
        _host_port(address)  # its form first: a typo needs no Ray to be told
    try:
        import ray  # noqa: F401 (optional and heavy: only when asked for)
    except ImportError:
        raise ExecutorError(f"--executor ray needs Ray, which is not installed: install it with "
                           f"{INSTALL_RAY} (or `make setup`) in the kit's checkout.") from None
    if address is not None and address != "auto":
        _probe(address)


def _host_port(address: str) -> tuple[str, int]:
    rest = address.split("://", 1)[1] if "://" in address else address
    host, sep, port = rest.rstrip("/").rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ExecutorError(f"--address '{address}' is not host:port (for example 127.0.0.1:6379, "
                           f"ray://head:10001 or auto).")
    return host.strip("[]"), int(port)


def _probe(address: str) -> None:
    """A TCP connection to the address, so that a wrong one fails in seconds, not after Ray's
    own minute of retries."""
    host, port = _host_port(address)
    try:
        with socket.create_connection((host, port), timeout=PROBE_TIMEOUT_S):
            pass
    except OSError as err:
        reason = "no answer" if isinstance(err, TimeoutError) else (err.strerror or str(err))
        raise ExecutorError(f"--executor ray --address {address}: nothing answered a TCP connection "
                           f"to {host}:{port} ({reason}, {PROBE_TIMEOUT_S:g} s timeout); start the "
                           f"cluster there with `ray start --head --port={port}`, or leave out "
                           f"--address for a Ray on this machine.") from None


def code_fingerprint() -> str:
    """SHA-256 over the names and contents of explore_kit's .py files and map files, as this
    process imports them: equal fingerprints mean the same training code and maps."""
    digest = hashlib.sha256()
    roots = [Path(explore_kit.__file__).parent, maps._maps_root()]
    for root in roots:
        for path in sorted(p for p in root.rglob("*") if p.is_file() and p.suffix in
                           {".py", ".yaml", ".csv", ".pgm", ".urdf"} and "__pycache__" not in p.parts):
            digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _worker_code() -> tuple[str, str]:
    return code_fingerprint(), str(Path(explore_kit.__file__).resolve().parent)


def run_tasks(tasks, fn, executor: str = "local", address: str | None = None,
              jobs: int | None = None) -> list:
    """[fn(task) for task in tasks], in order, run in parallel on `executor` (module docstring).
    `jobs`: processes (local) or the CPUs of a local Ray; default one per core. A task that
    raises stops the call with its exception."""
    check_executor(executor, address)
    tasks = list(tasks)
    jobs = jobs or default_jobs()
    if executor == "ray":
        return _run_ray(tasks, fn, address, jobs)
    if jobs == 1 or len(tasks) <= 1:
        return [fn(task) for task in tasks]
    with mp.get_context("spawn").Pool(min(jobs, len(tasks))) as pool:
        return pool.map(fn, tasks, chunksize=1)


def _run_ray(tasks, fn, address, jobs) -> list:
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no usage report leaves this machine
    import ray  # optional and heavy: only when asked for

    started = not ray.is_initialized()
    if started:
        try:
            if address is None:
                # "local": a new Ray of our own, even where another one runs on this machine.
                ray.init(address="local", num_cpus=jobs, include_dashboard=False, log_to_driver=False,
                         object_store_memory=RAY_OBJECT_STORE_BYTES, configure_logging=False)
            else:
                ray.init(address=address, log_to_driver=False, configure_logging=False)
        except Exception as err:  # Ray's own errors differ between versions and address kinds
            where = f"the Ray cluster at {address}" if address else "a local Ray"
            raise ExecutorError(f"--executor ray: could not start or reach {where} "
                               f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}).") from None
    try:
        ours, here = code_fingerprint(), str(Path(__file__).resolve().parent)
        theirs, there = ray.get(ray.remote(num_cpus=1)(_worker_code).remote())
        if theirs != ours:
            raise ExecutorError(f"--executor ray: a Ray worker imports explore_kit from {there}, "
                               f"whose sources differ from this one's ({here}): install the same "
                               f"commit on every node ({INSTALL_RAY}).")
        remote = ray.remote(num_cpus=1, max_retries=0)(fn)
        return ray.get([remote.remote(task) for task in tasks])
    finally:
        if started:
            ray.shutdown()
