"""A fingerprint of the numbers the kit makes, to show that a change moved none of them.

Hashes (sha256, 16 hex digits) of: train() with the paper preset, seed 0, N episodes (default 6)
for each reward (log.csv but wall_s, last.pt), the paper's test of that last.pt on Map-2
(test.csv), a two-member population (logs, best.pt), and reflex, frontier and random from five
fixed Map-2 starts (every result column and the coverage curves). Compare two commits on ONE
machine (the last bits depend on the CPU: docs/developers.md):

    .venv/bin/python scripts/fingerprint.py > after.txt
    git worktree add /tmp/before OLD && (cd /tmp/before && OLD=1 PYTHONPATH=/tmp/before \
        /path/to/.venv/bin/python /path/to/scripts/fingerprint.py > before.txt)
    diff before.txt after.txt

OLD=1 prefers the flat module names of commits before the house in rooms (explore_kit.train,
explore_kit.population, ...); ONLY_BASE=1 hashes only the baselines.
"""
import hashlib, sys, tempfile
from dataclasses import replace
from pathlib import Path

import importlib
import os
def imp(*names):
    for n in (names[::-1] if os.environ.get("OLD") else names):
        try:
            return importlib.import_module(n)
        except ImportError:
            pass
    raise ImportError(names)

config = imp("explore_kit.config")
train_mod = imp("explore_kit.learn.train", "explore_kit.train")
pop = imp("explore_kit.learn.fast.population", "explore_kit.population")
proto = imp("explore_kit.evaluate.protocol", "explore_kit.evaluation")
base = imp("explore_kit.evaluate.baselines", "explore_kit.baselines")
print("using", train_mod.__file__, file=sys.stderr)

def h(path):
    lines = [l.rsplit(",", 1)[0] for l in Path(path).read_text().splitlines()]
    return hashlib.sha256("\n".join(lines).encode()).hexdigest()[:16]

def hb(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]

out = Path(tempfile.mkdtemp())
for reward in (() if os.environ.get("ONLY_BASE") else ("extrinsic", "curiosity")):
    d = out / reward
    train_mod.train(replace(config.paper(), episodes=int(sys.argv[1]) if len(sys.argv) > 1 else 6), reward=reward, seed=0, out_dir=d, progress=False)
    print(reward, "log", h(d / "log.csv"), "last.pt", hb(d / "last.pt"))
    val = imp("explore_kit.learn.validation", "explore_kit.train")
    rows = val.evaluate(d / "last.pt", map="map2", episodes=4, out_dir=d / "t")
    print(reward, "paper test", h(d / "t" / "test.csv"))
if not os.environ.get("ONLY_BASE"):
  q = config.quick()
  tiny = replace(q, episodes=5, eval_episodes=2, env=config.EnvConfig(max_steps=60), validation_every=2, validation_starts=1)
  runs = [("curiosity", 3, out / "pop" / "c3", None), ("extrinsic", 4, out / "pop" / "e4", None)]
  pop.train_population(tiny, runs=runs)
  for r in runs:
    print("population", r[2].name, "log", h(r[2] / "log.csv"), "val", h(r[2] / "validation.csv"), "best.pt", hb(r[2] / "best.pt"))
starts_mod = imp("explore_kit.world.starts", "explore_kit.evaluation")
starts = starts_mod.load_start_set("map2", "test")[:5]
for name in ("reflex", "frontier", "random"):
    res = proto.run_on_starts(base.make_baseline(name), "map2", starts)
    print("baseline", name, [sorted(r.row.items()) for r in res], hashlib.sha256(b"".join(r.curve_m2.tobytes() for r in res)).hexdigest()[:16])
