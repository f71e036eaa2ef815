"""A training run's folder on disk: its file names, its lock, its checkpoints.

One run per folder. `RunFolder.open` takes the folder's lock before anything is written and
holds it for the run; a second process is refused with the holder's pid. A checkpoint is
written at the end of every episode, atomically (a temporary file, fsync, rename), so a run
killed at any moment (`kill -9`, a closed laptop, a full disk) loses at most the episode in
progress, and `resume=True` goes on from the last complete one, exactly: the same log, byte for
byte but `wall_s`, and the same best.pt and last.pt as a run never interrupted.

Files of a run (names in this module only):

    config.json       what the run is: map, reward, seed, config, and the command that resumes it
    log.csv           one row per training episode
    validation.csv    one row per validation check
    best.pt           the policy the selection rule picked; best_paper.pt the paper's pick
    last.pt           the policy after the last episode
    checkpoint.pt     everything needed to go on (removed when the run is complete)
    replay.npy        the replay memory, updated in place by each checkpoint (removed with it)
    .lock             held while a process works on the folder
    .replaced/        the run --overwrite replaces, until the new one's first checkpoint

Nothing the user had is lost: `open` changes nothing until the lock is held and the folder
is checked; a new run that ends before its first checkpoint (refused, failed, interrupted)
leaves the folder as it found it; --overwrite moves the old run aside and removes it only
once the new one has written its first checkpoint (a process killed before that gets the old
run back at the next `open`).

The replay memory (20,000 scans, 32 MB) is too large to rewrite every episode. So each
checkpoint holds only the transitions added since the last one, and `replay.npy` is patched
with them after the checkpoint is safely on disk. Patching is idempotent: a process killed in
the middle leaves slots that the next load rewrites from the same checkpoint.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import torch

from explore_kit.config import from_dict
from explore_kit.store.atomic import atomic_write, save_torch
from explore_kit.store.lock import LOCK_FILE, FolderLock, process_alive
from explore_kit.store.logs import CsvLog, check_log
from explore_kit.store.replay_file import REPLAY_FIELDS, last_slots, patch_replay_file

LOG_FILE, VALIDATION_FILE, CONFIG_FILE = "log.csv", "validation.csv", "config.json"
BEST_FILE, BEST_PAPER_FILE, LAST_FILE = "best.pt", "best_paper.pt", "last.pt"
CHECKPOINT_FILE, REPLAY_FILE = "checkpoint.pt", "replay.npy"
MAP_DIGEST = "map_digest"
"""The key of the map's content digest in config.json (a run written before it had none)."""
ASIDE_DIR = ".replaced"
"""Where --overwrite keeps the run it replaces until the new run's first checkpoint."""
LOG_COLUMNS = (
    "episode", "steps", "return_extrinsic", "return_intrinsic", "mean_intrinsic", "coverage",
    "coverage_m2", "epsilon", "loss_q", "loss_forward", "wall_s",
)
"""log.csv: one row per training episode (returns in reward units, coverage as a fraction and
in m², the mean TD and forward-model losses of the episode's updates, wall time [s])."""
VALIDATION_COLUMNS = ("episode", "explored_m2_mean", "steps_mean", "collisions", "wall_s")
"""validation.csv: one row per validation check (mean explored area [m²] and steps)."""
RUN_FILES = (LOG_FILE, VALIDATION_FILE, CONFIG_FILE, BEST_FILE, BEST_PAPER_FILE, LAST_FILE,
             CHECKPOINT_FILE, REPLAY_FILE)


def run_name(reward: str, seed) -> str:
    """The folder name of one training run inside a reproduction: 'curiosity_seed3'
    (seed "*": the glob pattern of all of a reward's runs)."""
    return f"{reward}_seed{seed}"


def run_seed(folder) -> int:
    """The seed in a run folder's name: 'curiosity_seed3' -> 3."""
    return int(Path(folder).name.rsplit("_seed", 1)[1])


# --- context ----------------------------------------------------------------------------------


def first_difference(saved, now, prefix: str = "") -> str | None:
    """The first key path where two JSON-like values differ, with both values, or None."""
    if isinstance(saved, dict) and isinstance(now, dict):
        for key in sorted(set(saved) | set(now)):
            found = first_difference(saved.get(key), now.get(key), f"{prefix}{key}.")
            if found:
                return found
        return None
    if saved != now:
        return f"{prefix.rstrip('.')}: {saved!r} in the run, {now!r} now"
    return None


# --- the folder ---------------------------------------------------------------------------------


class RunFolder:
    """The folder of one training run, from `open` (lock, checks) to `close` (unlock).

    path: the folder; created if missing. overwrite: empty a folder that holds a run first.
    resume: continue the run in the folder from its checkpoint (or from the start if it was
    cut before its first episode ended). resume_command: the command printed when the run is
    cut, pasted to resume it (default: the matching `explore-kit train` call).
    """

    def __init__(self, path, *, overwrite: bool = False, resume: bool = False,
                 resume_command: str | None = None):
        if overwrite and resume:
            raise ValueError("Pass either overwrite or resume, not both.")
        self.path = Path(path)
        self.overwrite, self.resume = overwrite, resume
        self.resume_command = resume_command
        self.lock = FolderLock(self.path)
        self.context: dict | None = None
        self.logs: dict[str, CsvLog] = {}
        self._new_run = False      # this open started a run (not resume): undone if it keeps nothing
        self._created = False      # this open created the folder
        self._kept = False         # a checkpoint (or the end) of this open's run is on disk
        self._had: set[str] = set()  # run files in the folder before a new run (never removed)

    def file(self, name: str) -> Path:
        return self.path / name

    # opening

    def open(self, context: dict) -> dict | None:
        """Lock the folder and check it against this run; returns the checkpoint to resume from
        (None: start at episode 0).

        context: {"map", "reward", "seed", "config"} as JSON values. ValueError in one sentence
        if the folder holds another run, or a run while neither overwrite nor resume is set.
        """
        if self.path.exists() and not self.path.is_dir():
            raise ValueError(f"Output path '{self.path}' is a file, not a folder.")
        self._created = not self.path.exists()
        self.path.mkdir(parents=True, exist_ok=True)
        try:
            self.lock.acquire(" ".join([Path(sys.argv[0]).name, *sys.argv[1:]]))
        except BaseException:
            self._remove_if_created()
            raise
        try:
            self._restore_leftover_aside()
            return self._prepare(context)
        except BaseException:
            self.abandon()
            raise

    def _prepare(self, context: dict) -> dict | None:
        self.context = json.loads(json.dumps(context))  # tuples become lists, as in the file
        self._remove_temporaries()
        saved = self._saved_context()
        if self.overwrite:
            self._move_aside()
            self._new_run = True
        else:
            self._refuse(saved, self.context)
            if not self.resume:
                self._new_run = True
                self._had = {name for name in RUN_FILES if self.file(name).exists()}
        checkpoint = self._load_checkpoint() if self.resume else None
        if not self.resume:  # a resumed run's config.json is rewritten once its logs are checked
            self._write_config()
        return checkpoint

    def _refuse(self, saved: dict | None, context: dict) -> None:
        """ValueError in one sentence if this folder, holding `saved` (its config.json's
        context), cannot take the run `context` without --overwrite."""
        if self.resume:
            if saved is None:
                raise ValueError(f"Cannot resume: '{self.path}' holds no run (no {CONFIG_FILE}); "
                                 f"drop --resume to start one.")
            differs = self._difference(saved, context)
            if differs:
                raise ValueError(f"Cannot resume the run in '{self.path}': its {differs}; pass "
                                 f"the options it was started with, or --overwrite.")
            if self.is_complete():
                raise ValueError(f"The run in '{self.path}' is complete: nothing to resume.")
        elif saved is not None or self.file(LOG_FILE).exists():
            if self.is_complete():
                raise ValueError(f"Output folder '{self.path}' already holds a complete run: "
                                 f"pass --overwrite to replace it.")
            raise ValueError(f"Output folder '{self.path}' already holds an unfinished run: "
                             f"pass --resume to continue it or --overwrite to start again.")

    def check_can_open(self, context: dict) -> None:
        """`open`'s refusals, read-only and without the lock, so that a run refused by its
        folder is refused before anything is built (a run's validator writes its start set).
        A folder with a leftover `--overwrite` (ASIDE_DIR), or with a lock file (another process
        may hold it), is left to `open`, which restores or names it first; `open` checks
        everything again either way."""
        if (self.overwrite or not self.path.is_dir() or self.file(ASIDE_DIR).exists()
                or self.file(LOCK_FILE).exists()):
            return
        self._refuse(self._saved_context(), json.loads(json.dumps(context)))

    def check_same_run(self, context: dict) -> None:
        """ValueError naming what differs if the folder's run is not `context`'s."""
        saved = self._saved_context()
        differs = self._difference(saved or {}, json.loads(json.dumps(context)))
        if differs:
            raise ValueError(f"Run folder '{self.path}' holds another run (its {differs}): "
                             f"pass --overwrite to train it again.")

    @staticmethod
    def _difference(saved: dict, now: dict) -> str | None:
        """`first_difference` of two contexts; a map digest the run did not record (a folder
        written before digests were) is not compared."""
        if MAP_DIGEST not in saved or MAP_DIGEST not in now:
            saved = {k: v for k, v in saved.items() if k != MAP_DIGEST}
            now = {k: v for k, v in now.items() if k != MAP_DIGEST}
        elif saved[MAP_DIGEST] != now[MAP_DIGEST] and saved.get("map") == now.get("map"):
            return (f"map {now.get('map')!r} was changed since the run began (content digest "
                    f"{saved[MAP_DIGEST]} in the run, {now[MAP_DIGEST]} now)")
        return first_difference(saved, now)

    def _remove_temporaries(self) -> None:
        """Remove the temporary files of writes cut by a killed process (`atomic_write`'s
        .NAME.PID.tmp): with the lock held, no other process is writing them."""
        for name in RUN_FILES:
            for temporary in self.path.glob(f".{name}.*.tmp"):
                pid = temporary.name[len(name) + 2:-len(".tmp")]
                if pid.isdigit() and not process_alive(int(pid)):
                    temporary.unlink(missing_ok=True)

    def _saved_context(self) -> dict | None:
        path = self.file(CONFIG_FILE)
        if not path.is_file():  # missing, or not a regular file (never read a device)
            return None
        try:
            saved = json.loads(path.read_text())
        except ValueError:
            raise ValueError(f"'{path}' is not valid JSON: pass --overwrite to start the run "
                             f"again.") from None
        context = {key: saved.get(key) for key in ("map", "reward", "seed", "config")}
        if MAP_DIGEST in saved:
            context[MAP_DIGEST] = saved[MAP_DIGEST]
        try:  # a config stored before a field was added reads with that field's default
            context["config"] = json.loads(json.dumps(from_dict(context["config"]).to_dict()))
        except (ValueError, TypeError, AttributeError):
            pass  # unknown fields: compared as stored, so the refusal names them
        return context

    def _move_aside(self) -> None:
        """For --overwrite: move everything in the folder but the lock into ASIDE_DIR, if it is
        a run folder (or empty). `_drop_aside` removes it once the new run has a checkpoint;
        `abandon` puts it back if the new run keeps nothing."""
        entries = [p for p in self.path.iterdir() if p.name not in (LOCK_FILE, ASIDE_DIR)]
        known = set(RUN_FILES) | {"tests", "made_by.json"}
        strangers = [p.name for p in entries if p.name not in known and not p.name.startswith(".")]
        if strangers:
            raise ValueError(f"Refusing to empty '{self.path}' for --overwrite: it holds "
                             f"{strangers[0]!r}, which no run writes; choose another --out.")
        if not entries:
            return
        aside = self.file(ASIDE_DIR)
        aside.mkdir()
        for entry in entries:
            entry.rename(aside / entry.name)

    def _drop_aside(self) -> None:
        """The new run is on disk: remove the run it replaced (renamed first, so a process
        killed while removing it never leaves half an old run to restore)."""
        self._kept = True
        aside = self.file(ASIDE_DIR)
        if aside.exists():
            removing = self.file(ASIDE_DIR + ".removing")
            aside.rename(removing)
            shutil.rmtree(removing)

    def _restore_leftover_aside(self) -> None:
        """A process killed while replacing a run: drop the old run if the new one has a
        checkpoint or is complete, else put the old run back."""
        shutil.rmtree(self.file(ASIDE_DIR + ".removing"), ignore_errors=True)
        if not self.file(ASIDE_DIR).exists():
            return
        if self.file(CHECKPOINT_FILE).exists() or self.file(LAST_FILE).exists():
            self._drop_aside()
            self._kept = False
        else:
            self._put_back()

    def _put_back(self) -> None:
        """Remove what a run that kept nothing wrote, and move the replaced run back."""
        for name in set(RUN_FILES) - self._had:
            path = self.file(name)
            shutil.rmtree(path) if path.is_dir() else path.unlink(missing_ok=True)
        aside = self.file(ASIDE_DIR)
        if aside.exists():
            for entry in aside.iterdir():
                entry.rename(self.file(entry.name))
            aside.rmdir()

    def abandon(self) -> None:
        """This open's new run ends before its first checkpoint (refused, failed, interrupted):
        leave the folder as it was before `open` (the replaced run back, a created folder
        removed) and release the lock. A resumed run's files are never touched."""
        for log in self.logs.values():
            log.close()
        self.logs = {}
        if self.lock.handle is None:
            return
        if self._new_run and not self._kept:
            self._put_back()
            self._new_run = False
        self.lock.release()
        self._remove_if_created()

    def _remove_if_created(self) -> None:
        if self._created:
            try:
                self.path.rmdir()  # only if empty
            except OSError:
                pass

    def _write_config(self) -> None:
        text = json.dumps({**self.context, "resume_command": self.resume_command}, indent=2)
        atomic_write(self.file(CONFIG_FILE), text.encode())

    def is_complete(self) -> bool:
        """True if the run ended: last.pt is written and no checkpoint is left."""
        return self.file(LAST_FILE).exists() and not self.file(CHECKPOINT_FILE).exists()

    # logs and policies

    def open_logs(self, first_episode: int, validation: bool, validation_every: int = 1) -> None:
        """Open log.csv (and validation.csv) for episodes from `first_episode` on: rows of
        later episodes, left by a run cut after logging them, are dropped.

        Resuming (first_episode > 0), the logs must hold what the checkpoint counts: a header
        and one row per episode before it (validation.csv one per check, every
        `validation_every` episodes); ValueError naming the file otherwise, nothing changed."""
        files = {LOG_FILE: (LOG_COLUMNS, list(range(first_episode)))}
        if validation:
            checks = [e for e in range(first_episode) if (e + 1) % validation_every == 0]
            files[VALIDATION_FILE] = (VALIDATION_COLUMNS, checks)
        append = first_episode > 0
        if append:
            for name, (columns, episodes) in files.items():
                check_log(self.file(name), columns, episodes, first_episode,
                          f"the checkpoint in '{self.path}' is after {first_episode} episodes "
                          f"({len(episodes)} rows expected): the run cannot be resumed from "
                          f"it; pass --overwrite to start again")
        if self.resume:
            self._write_config()  # the resume command of this call, the map's digest
        for name, (columns, _) in files.items():
            self.logs[name] = CsvLog(self.file(name), columns, append=append)

    def log_episode(self, row: dict) -> None:
        self.logs[LOG_FILE].write(row)

    def log_validation(self, check: dict) -> None:
        self.logs[VALIDATION_FILE].write(check)

    def save_policy(self, name: str, agent) -> None:
        """The agent's state_dict as `name` (best.pt, best_paper.pt, last.pt), atomically;
        `agent.load_policy` reads it."""
        save_torch(self.file(name), agent.state_dict())

    # checkpoints

    def _load_checkpoint(self) -> dict | None:
        path = self.file(CHECKPOINT_FILE)
        if not path.exists():
            return None  # cut before its first episode ended: start again from episode 0
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as error:
            raise ValueError(f"Checkpoint '{path}' is corrupt or not an explore_kit "
                             f"checkpoint ({type(error).__name__}): pass --overwrite to start "
                             f"again.") from error
        if not isinstance(state, dict) or state.get("format") != 1 or "replay" not in state:
            raise ValueError(f"Checkpoint '{path}' was not written by this version of "
                             f"explore_kit: pass --overwrite to start again.")
        return state

    def save_checkpoint(self, state: dict, buffer, added: int) -> None:
        """Write `state` and the replay transitions added since the last checkpoint.

        state: the run's state as tensors and JSON strings (`torch.load(weights_only=True)`
        must read it). buffer: the ReplayBuffer; added: transitions added since the last call.
        """
        for log in self.logs.values():  # the rows this checkpoint counts are on disk first
            log.sync()
        slots = last_slots(buffer, added)
        replay = {"next_index": buffer.next_index, "size": buffer.size,
                  "slots": torch.from_numpy(slots)}
        for name in REPLAY_FIELDS:
            replay[name] = torch.from_numpy(getattr(buffer, name)[slots].copy())
        save_torch(self.file(CHECKPOINT_FILE), {**state, "format": 1, "replay": replay})
        patch_replay_file(self.file(REPLAY_FILE), buffer, replay)
        if not self._kept:
            self._drop_aside()

    def restore_replay(self, checkpoint: dict, buffer) -> None:
        """Fill `buffer` from replay.npy and the checkpoint's last transitions."""
        replay = checkpoint["replay"]
        path = self.file(REPLAY_FILE)
        if not path.exists() and int(replay["size"]) > len(replay["slots"]):
            raise ValueError(f"The replay memory '{path}' is missing: pass --overwrite to start "
                             f"again.")
        ring = patch_replay_file(path, buffer, replay)
        for name in REPLAY_FIELDS:
            getattr(buffer, name)[:] = ring[name]
        buffer.next_index, buffer.size = int(replay["next_index"]), int(replay["size"])

    # ending

    def finish(self) -> None:
        """The run is complete: nothing is left to resume."""
        self._drop_aside()
        self.file(CHECKPOINT_FILE).unlink(missing_ok=True)
        self.file(REPLAY_FILE).unlink(missing_ok=True)

    def close(self) -> None:
        """Close the logs and release the lock; a new run that kept nothing (no checkpoint)
        is undone (`abandon`)."""
        self.abandon()

    def print_resume_hint(self, episode: int) -> None:
        if self._new_run and not self._kept:
            print(f"\nStopped in episode {episode}, before its first checkpoint: nothing of this "
                  f"run is kept, and '{self.path}' is left as it was.")
            return
        print(f"\nStopped in episode {episode}; episodes 0 to {episode - 1} are kept in "
              f"{self.path}. Resume with: {self.resume_command}")
