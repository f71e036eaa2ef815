"""`explore-kit train-explorer`: train the learned explorer, one run per seed, into one folder.

    results/explorer/seed0/   config.json (reward "explorer"), best.pt, last.pt, train.csv,
                              validation.csv, checkpoint.pt (for --resume)
    results/explorer/runs.json   per seed: env steps, wall time [s], steps per second, the
                                 best validation m², the command and the commit

`explore-kit compare --policies reflex,frontier,results/explorer ...` then tests every seed's
best.pt from the kit's fixed starts, like any other policy.
"""

from __future__ import annotations

import csv
import json
from dataclasses import replace
from pathlib import Path

from explore_kit.learn.explorer_train import ExplorerTrainConfig, train_explorer
from explore_kit.store.manifest import git_commit


def train_seeds(seeds, out_dir, total_steps: int | None = None, resume: bool = False,
                config: ExplorerTrainConfig | None = None, command: str = "",
                progress: bool = True) -> dict:
    """Train one explorer per seed into out_dir/seed<N>; returns (and writes) runs.json."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base = config if config is not None else ExplorerTrainConfig()
    if total_steps is not None:
        base = replace(base, total_steps=int(total_steps))
    record_path = out / "runs.json"
    record = json.loads(record_path.read_text()) if record_path.is_file() else {"runs": {}}
    commit, dirty = git_commit()
    for seed in seeds:
        run = train_explorer(replace(base, seed=int(seed)), out / f"seed{seed}", resume=resume,
                             progress=progress)
        with open(run / "train.csv", newline="") as f:
            last = list(csv.DictReader(f))[-1]
        elapsed = float(last["elapsed_s"])  # summed over resumed calls (the checkpoint keeps it)
        record["runs"][f"seed{seed}"] = {
            "seed": int(seed), "env_steps": int(last["env_steps"]), "train_wall_s": round(elapsed, 1),
            "steps_per_s": round(int(last["env_steps"]) / elapsed, 1), "commit": commit,
            "dirty": dirty, "command": command, "settings": base.to_dict() | {"seed": int(seed)}}
        record_path.write_text(json.dumps(record, indent=2) + "\n")
    return record
