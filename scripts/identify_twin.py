"""Identify the twin's motion from pybullet and measure it: python scripts/identify_twin.py.

Records ExploreEnv trajectories of three policies (random on map1, the reflex rule on map2,
the frontier baseline on real/depot; seeded), fits motion.substep's parameters to 10-step
rollouts of all three, then prints the parameter vector (for world.IDENTIFIED_MOTION) and
the one-step, 20-step and longer-horizon errors of the fit, per policy, on a second,
held-out recording of each, and the error along one whole episode of each. About two minutes on one core.

`--floor FILE` instead measures, per policy, the floor under any planar twin's one-step error
(identify.hidden_state_spread: pybullet's next pose when what a planar state leaves out is
drawn from other states) and writes it as JSON with the command and commit (results/twin_floor.json).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.store.manifest import git_commit
from explore_kit.world.twin.identify import (RandomRule, ReflexRule, episode_errors, fit_motion,
                                             hidden_state_spread, horizon_errors, one_step_errors,
                                             record_transitions, summary)
from explore_kit.world.twin.world import IDENTIFIED_MOTION


def policies(config):
    from explore_kit.evaluate.baselines import make_baseline

    return {"random": (RandomRule(), "map1", 30), "reflex": (ReflexRule(config), "map2", 6),
            "frontier": (make_baseline("frontier", config), "real/depot", 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-fit", action="store_true", help="only measure IDENTIFIED_MOTION")
    parser.add_argument("--floor", metavar="FILE", help="measure the planar floor, write it as JSON")
    args = parser.parse_args()
    config = EnvConfig()
    if args.floor:
        return write_floor(config, args.floor)
    train, test = {}, {}
    for name, (policy, map_name, episodes) in policies(config).items():
        train[name] = record_transitions(policy, map_name, episodes, seed=1)
        test[name] = record_transitions(policy, map_name, episodes, seed=2)
        print(f"recorded {name} on {map_name}: {len(train[name]['a'])} + {len(test[name]['a'])} steps")
    params = IDENTIFIED_MOTION
    if not args.no_fit:
        joined = {k: np.concatenate([d[k] for d in train.values()]) for k in train["random"]}
        # Episode numbers must stay distinct across the joined recordings.
        joined["ep"] = np.concatenate([d["ep"] + 10_000 * i for i, d in enumerate(train.values())])
        params = fit_motion(joined, IDENTIFIED_MOTION)
        print("fitted motion parameters:", np.array2string(params, precision=8, separator=", "))
    for name, data in test.items():
        print(name, "one step:", summary(*one_step_errors(data, params)))
        for horizon in (20, 100, 300):
            pos, head = horizon_errors(data, params, horizon, 10 if horizon == 20 else 100)
            if len(pos):
                print(f"  {horizon} steps:", summary(pos[:, -1], head[:, -1]))
        # One whole episode: the error after each step, every 50 steps.
        longest = int(np.bincount(data["ep"]).argmax())
        pos, head = episode_errors(data, params, longest)
        marks = ", ".join(f"{k + 1}: {pos[k] * 100:.1f} cm {np.degrees(head[k]):.1f} deg"
                          for k in range(49, len(pos), 50))
        print(f"  episode {longest} ({len(pos)} steps from step 12; contact steps included):", marks)


def write_floor(config, path: str) -> None:
    """hidden_state_spread of each policy (600 states, 8 draws each), its summary to `path`."""
    commit, dirty = git_commit()
    floor = {"command": "python scripts/identify_twin.py " + " ".join(sys.argv[1:]),
             "commit": commit, "uncommitted_changes": dirty, "policies": {}}
    for name, (policy, map_name, episodes) in policies(config).items():
        spread = hidden_state_spread(policy, map_name, episodes=max(episodes, 3))
        floor["policies"][name] = {"map": map_name, **summary(spread["pos_m"], spread["heading_rad"]),
                                   "procedure_m": spread["procedure_m"]}
        print(name, "planar floor, one step:", floor["policies"][name])
    with open(path, "w") as out:
        json.dump(floor, out, indent=1)


if __name__ == "__main__":
    main()
