"""`make mutants`: break the training protocol one line at a time and expect the tests to notice.

Each mutant is a one-line change to the library that a slip of the keyboard could make. For
each, the library is copied to a temporary folder, the line is changed there (the checkout
is never touched), and the protocol and training tests run against the copy, without the
golden reference test. A mutant that no test catches is a hole in the tests: the script
then exits 1.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TESTS = ["tests/test_protocol.py", "tests/test_train.py"]

MUTANTS = [
    ("never sync the target net in training", "explore_kit/learn/train.py",
     "        run.agent.sync_target()",
     "        pass"),
    ("save best.pt after every episode", "explore_kit/learn/train.py",
     "    folder.log_episode(row)",
     "    folder.log_episode(row); folder.save_policy(BEST_FILE, run.agent)"),
    ("store a truncated episode as terminal", "explore_kit/learn/train.py",
     "            r_int, loss_q, loss_f = learner(obs, action, reward, next_obs, terminated)",
     "            r_int, loss_q, loss_f = learner(obs, action, reward, next_obs, terminated or truncated)"),
    ("train with epsilon 0", "explore_kit/learn/train.py",
     "            act = lambda obs: run.agent.act(obs, epsilon, run.rng)",
     "            act = lambda obs: run.agent.act(obs, 0.0, run.rng)"),
    ("drop the intrinsic reward from the stored reward", "explore_kit/learn/train.py",
     "        return reward + self.scale * r_int if self.curiosity is not None else reward",
     "        return reward"),
]


def mutate(copy: Path, file: str, line: str, replacement: str) -> None:
    """Replace `line`, which must occur exactly once in `file` of the copy."""
    path = copy / file
    text = path.read_text()
    lines = text.split("\n")
    found = [i for i, current in enumerate(lines) if current == line]
    if len(found) != 1:
        sys.exit(f"mutants: the line to change occurs {len(found)} times in {file}, not once: "
                 f"{line.strip()!r} (update scripts/mutants.py to the code)")
    lines[found[0]] = replacement
    path.write_text("\n".join(lines))


def caught(name: str, file: str, line: str, replacement: str) -> tuple[bool, str]:
    """Run the tests on a mutated copy; (caught, the first failing test or why not)."""
    with tempfile.TemporaryDirectory(prefix="mutant-") as folder:
        copy = Path(folder)
        for part in ("explore_kit", "tests", "maps"):
            shutil.copytree(ROOT / part, copy / part, ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copy(ROOT / "pyproject.toml", copy)
        mutate(copy, file, line, replacement)
        env = {**os.environ, "PYTHONPATH": str(copy)}
        result = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
                                 *TESTS], cwd=copy, env=env, capture_output=True, text=True)
        failed = [l for l in result.stdout.splitlines() if l.startswith(("FAILED", "ERROR"))]
        return result.returncode != 0, (failed[0] if failed else result.stdout.strip().splitlines()[-1])


def main() -> int:
    missed = 0
    for name, file, line, replacement in MUTANTS:
        start = time.perf_counter()
        is_caught, detail = caught(name, file, line, replacement)
        missed += not is_caught
        print(f"{'caught' if is_caught else 'MISSED'}  {name}  ({time.perf_counter() - start:.0f} s)\n"
              f"        {detail}", flush=True)
    print(f"\n{len(MUTANTS) - missed} of {len(MUTANTS)} mutants caught.")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
