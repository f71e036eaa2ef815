"""Do the two worlds measure the same? The baselines from a map's fixed test starts in pybullet
and in the twin: mean explored area [m²] in each, the paired difference (twin - pybullet) with a
95 % percentile-bootstrap interval over the starts (2,000 resamples, seed 0), the relative
difference, mean steps and collisions.

    .venv/bin/python scripts/worlds_agree.py map2 50    # MAP, number of starts (~5 min)

One JSON line per baseline on stdout; timings on stderr. Not a test (pybullet's frontier runs
take minutes); the issue's criterion: the interval holds 0, or the difference is under 5 % of
the mean.
"""
import sys, json, time
import numpy as np
from explore_kit.config import EnvConfig
from explore_kit.world.env import ExploreEnv
from explore_kit.world.episodes import run_test_episode
from explore_kit.world.starts import load_start_set
from explore_kit.evaluate.baselines import make_baseline

map_name = sys.argv[1]; n = int(sys.argv[2])
starts = load_start_set(map_name, "test")[:n]
out = {}
for name in ("random", "spin", "reflex", "wall", "frontier"):
    per = {}
    for sim in ("pybullet", "twin"):
        env = ExploreEnv(map_name, EnvConfig(), sim=sim)
        t = time.perf_counter()
        rows = [run_test_episode(env, make_baseline(name), s, seed=i).row for i, s in enumerate(starts)]
        env.close()
        per[sim] = rows
        print(name, sim, f"{time.perf_counter()-t:.0f} s", flush=True, file=sys.stderr)
    a = np.array([r["explored_m2"] for r in per["pybullet"]]); b = np.array([r["explored_m2"] for r in per["twin"]])
    d = b - a
    rng = np.random.default_rng(0)
    boots = [d[rng.integers(0, len(d), len(d))].mean() for _ in range(2000)]
    lo, hi = np.percentile(boots, [2.5, 97.5])
    out[name] = dict(pybullet_m2=a.mean(), twin_m2=b.mean(), diff=d.mean(), ci=[lo, hi],
                     rel=abs(d.mean()) / a.mean(),
                     steps=[np.mean([r["steps"] for r in per[s]]) for s in ("pybullet", "twin")],
                     collisions=[sum(r["collided"] for r in per[s]) for s in ("pybullet", "twin")])
    print(name, json.dumps(out[name], default=float), flush=True)
