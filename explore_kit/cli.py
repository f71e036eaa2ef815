"""`explore-kit`: the kit's command line (train, evaluate, reproduce, compare, study, bench, demo).

Each command imports what it runs when it runs (torch, Rerun and the experiments take seconds
to import), so `explore-kit --help` and a mistyped argument answer at once.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from dataclasses import replace

import numpy as np

from explore_kit import __version__
from explore_kit import cli_arguments as arguments
from explore_kit import cli_course, cli_explorer, cli_grade, cli_worlds
from explore_kit.config import paper
from explore_kit.config import SIMS, default_sim
from explore_kit.config import quick as quick_preset
from explore_kit.world.env import ExploreEnv


def _cmd_bench(args) -> int:
    from explore_kit.experiments import bench

    bench.main(json_path=args.json, quick=args.quick)
    return 0


def _cmd_demo(args) -> int:
    """Drive the robot with random actions on a map and print what it explored."""
    env = ExploreEnv(args.map)
    rng = np.random.default_rng(args.seed)
    for episode in range(args.episodes):
        _, info = env.reset(seed=args.seed + episode)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(int(rng.integers(3)))
            done = terminated or truncated
        end = "collided" if info["collided"] else "time limit"
        print(f"episode {episode}: {info['step']:3d} steps ({end}), explored "
              f"{info['coverage_m2']:5.1f} m² = {100 * info['coverage']:4.1f} % of {env.map.name}")
    env.close()
    return 0


def _config(quick: bool, episodes: int | None = None):
    config = quick_preset() if quick else paper()
    return config if episodes is None else replace(config, episodes=episodes)


def with_sim(config, sim: str | None):
    """`config` in the world `sim` (--sim); None: pybullet where it imports, else the twin,
    said once (config.default_sim). The config's sim is the world that runs."""
    sim = default_sim() if sim is None else sim
    return config if sim == config.env.sim else replace(config, env=replace(config.env, sim=sim))


def _check_recording_path(path):
    """Refuse a recording path that cannot be written, before any training starts."""
    if path is None:
        return None
    from explore_kit.show.recording import check_recording_path  # Rerun: seconds to import

    return check_recording_path(path)


def _recorder(path, blueprint="default", recording_id=None, **properties):
    """A Recorder for `path` whose properties say what made it (kit version and the rest)."""
    from explore_kit.show.recording import Recorder  # Rerun: seconds to import

    return Recorder(path, properties={"kit_version": __version__, **properties},
                    blueprint=blueprint, recording_id=recording_id)


def _lock_recording(path, argv):
    """The lock of a --rrd (None without one): a second run writing the same recording, from
    another --out, is refused in one sentence naming the pid that writes it."""
    from explore_kit.store.lock import RecordingLock

    if path is None:
        return None
    lock = RecordingLock(path)
    lock.acquire(" ".join(["explore-kit", *argv]))
    return lock


def _resume_command(argv: list[str]) -> str:
    """The command line that resumes this call: the same arguments, --resume for --overwrite."""
    words = [word for word in argv if word != "--overwrite"]
    return shlex.join(["explore-kit", *words, *([] if "--resume" in words else ["--resume"])])


def _continued_recording(path):
    """The segment a resumed run records beside `path` (NAME-2.rrd, NAME-3.rrd, ...) under
    `path`'s recording id, so the episodes already in `path` stay and the two join."""
    from explore_kit.show.recording.recorder import next_segment, recording_id_of

    return next_segment(path), recording_id_of(path)


def _print_segments(first, segment) -> None:
    """Once a resumed run's segment is written: where its episodes are, how to join them."""
    from explore_kit.show.recording.recorder import join_command

    if segment.exists():
        print(f"Resumed: the earlier episodes stay in {first}; the rest is recorded in {segment} "
              f"(open both with: rerun {first} {segment}; join them with: {join_command(first)}).")


def _cmd_train(args) -> int:
    from explore_kit.learn.runtime import set_torch_for_small_nets

    set_torch_for_small_nets()
    config = with_sim(_config(args.quick, args.episodes), args.sim)
    if args.scale is not None:
        config = replace(config, curiosity=replace(config.curiosity, scale=args.scale))
    first = _check_recording_path(args.rrd)
    lock = _lock_recording(first, args.argv)
    try:
        return _train_recorded(args, config, first)
    finally:
        if lock is not None:
            lock.release()


def _train_recorded(args, config, first) -> int:
    """`explore-kit train` once its recording (`first`, or None) is locked: a resumed run whose
    recording exists records its segment beside it (`_continued_recording`)."""
    from explore_kit.learn.train import train
    from explore_kit.store.run_folder import RunFolder

    rrd, recording_id = first, None
    if first is not None and args.resume and first.exists():
        rrd, recording_id = _continued_recording(first)
    folder = RunFolder(args.out, overwrite=args.overwrite, resume=args.resume,
                       resume_command=_resume_command(args.argv))
    recorder = _recorder(rrd, map=args.map, reward=args.reward, seed=args.seed,
                         config=config.to_dict(), recording_id=recording_id) if rrd else None
    try:
        rows = train(config, map=args.map, reward=args.reward, seed=args.seed, out_dir=folder,
                     recorder=recorder, record_every=args.record_every)
    except KeyboardInterrupt:
        return 130
    finally:
        if recorder is not None:
            recorder.close()
            if rrd != first:
                _print_segments(first, rrd)
    best = max(rows, key=lambda r: r["steps"]) if rows else None
    if best:
        print(f"done: {len(rows)} episodes; longest episode {best['steps']} steps "
              f"(episode {best['episode']}); policies in {args.out}")
    return 0


def _cmd_evaluate(args) -> int:
    from explore_kit.learn.runtime import set_torch_for_small_nets
    from explore_kit.learn.train import evaluate

    set_torch_for_small_nets()
    config = with_sim(_config(args.quick), args.sim)
    rrd = _check_recording_path(args.rrd)
    lock, recorder = _lock_recording(rrd, args.argv), None
    try:
        recorder = _recorder(rrd, map=args.map, policy=str(args.policy), seed=args.seed,
                             config=config.to_dict()) if rrd else None
        rows = evaluate(args.policy, map=args.map, episodes=args.episodes, seed=args.seed,
                        config=config, recorder=recorder, out_dir=args.out, progress=True)
    finally:
        if recorder is not None:
            recorder.close()
        if lock is not None:
            lock.release()
    for row in rows:
        end = "collided" if row["collided"] else "time limit"
        print(f"episode {row['episode']}: {row['steps']:3d} steps ({end}), explored {row['coverage_m2']:.1f} m²")
    steps = [r["steps"] for r in rows]
    print(f"steps: max {max(steps)}, min {min(steps)}, mean {sum(steps) / len(steps):.1f}")
    if rrd:
        print(f"recording: {rrd}  (open it with: rerun {rrd})")
    return 0


def _cmd_reproduce(args) -> int:
    from explore_kit.experiments.reproduce import TRAIN_SIM, reproduce, summary_table

    config = with_sim(_config(args.quick, args.episodes), args.train_sim or TRAIN_SIM)
    test_sim = with_sim(config, args.test_sim).env.sim
    rrd = _check_recording_path(args.rrd) if args.rrd else None

    def side_by_side_recorder(path):
        """The Map-2 test of both policies, one recording, curiosity and extrinsic side by side."""
        return _recorder(rrd or path, blueprint="side_by_side", map="map2", reward="both",
                         seed=args.seeds[0], config=config.to_dict())

    factory = None if args.no_rrd else side_by_side_recorder
    summary = reproduce(args.out, seeds=args.seeds, config=config, jobs=args.jobs,
                        overwrite=args.overwrite, resume=args.resume, recorder_factory=factory,
                        maps=args.maps, baselines=args.baselines,
                        resume_command=_resume_command(args.argv),
                        executor=args.executor, address=args.address, test_sim=test_sim)
    print()
    print(summary_table(summary))
    wall = summary["wall_s"]
    print(f"\nwall time: {wall['total']:.0f} s ({wall['jobs']} processes); results in {args.out}")
    if factory is not None:
        path = rrd or f"{args.out}/test_map2.rrd"
        print(f"Map-2 test, both policies side by side: rerun {path}")
    return 0


def _cmd_compare(args) -> int:
    """Every policy from the same fixed starts of each map: table, CSV, JSON and figures."""
    from explore_kit.evaluate.compare import markdown
    from explore_kit.experiments.comparison import compare

    config = with_sim(_config(args.quick), args.sim).env
    result = compare(args.policies, args.maps, episodes=args.episodes, out_dir=args.out,
                     config=config, jobs=args.jobs)
    print(markdown(result))
    if args.out:
        print(f"compare.md, compare.csv, compare.json and figures in {args.out}")
    return 0


REWARD_CHOICES = ("extrinsic", "curiosity", "coverage", "curiosity+coverage")  # train.ALL_REWARDS
STUDY_ARMS = ("extrinsic", "curiosity", "curiosity-normalised", "rnd", "icm", "coverage")  # study.ARMS


def _cmd_study(args) -> int:
    """Six arms x N seeds on Map-1, scales swept on Map-1's validation starts, tested on Map-2
    and the real maps (explore_kit.experiments.study)."""
    from explore_kit.experiments.study import (DEFAULT_SEEDS, QUICK_SEEDS, QUICK_SWEEP_SEEDS, QUICK_SWEEP_VALUES,
                        SWEEP_SEEDS, markdown, quick_config, study, study_config)

    if args.quick:
        config = quick_config()
    else:
        config = study_config() if args.preset == "study" else paper()
    if args.episodes:
        config = replace(config, episodes=args.episodes)
    seeds = args.seeds or list(QUICK_SEEDS if args.quick else DEFAULT_SEEDS)
    result = study(args.out, arms=args.arms, seeds=seeds, config=config,
                   sweep_seeds=QUICK_SWEEP_SEEDS if args.quick else SWEEP_SEEDS,
                   sweep_values=QUICK_SWEEP_VALUES if args.quick else None,
                   maps=args.maps, baselines=args.baselines, jobs=args.jobs,
                   overwrite=args.overwrite, executor=args.executor, address=args.address,
                   progress=True)
    print(markdown(result).split("\n## Every comparison")[0])
    print(f"\nwall time: {result['wall_s']['total']:.0f} s; results in {args.out} (study.md, "
          f"study.json, study_iqm.png, compare.*, sweep.csv)")
    return 0


def _cmd_baseline(args) -> int:
    """A random policy's episode steps and explored area: the numbers in the maps' descriptions."""
    from explore_kit.learn.train import random_policy_baseline

    config = _config(False)
    config = replace(config, random_start=args.random_start)
    rows = random_policy_baseline(args.map, episodes=args.episodes, seed=args.seed, config=config)
    steps = np.array([r["steps"] for r in rows])
    area = np.array([r["coverage_m2"] for r in rows])
    start = "random free poses" if args.random_start else "the map's start"
    print(f"random policy on {args.map}, {args.episodes} episodes from {start}, seed {args.seed}: "
          f"steps mean {steps.mean():.1f} (median {np.median(steps):.1f}, max {steps.max()}), "
          f"explored {area.mean():.1f} m² = {100 * np.mean([r['coverage'] for r in rows]):.1f} %")
    return 0


def _cmd_snapshot(args) -> int:
    """One episode of a recording as a PNG (or GIF): map, explored cells, paths, last pose."""
    from explore_kit.show.snapshot import snapshot

    out = snapshot(args.rrd, args.out, episode=args.episode, roots=args.roots, frames=args.frames)
    print(f"wrote {out}")
    return 0


TEST_MAPS = ("map2", "real/tb3_sandbox", "real/depot")  # reproduce.TEST_MAPS, without importing torch
BASELINE_NAMES = ("random", "spin", "reflex", "wall", "frontier")  # reproduce.BASELINE_NAMES
EXECUTORS = ("local", "ray")  # executors.EXECUTORS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="explore-kit", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    bench = sub.add_parser("bench", help="measure speeds as ratios in one run")
    bench.add_argument("--json", metavar="PATH", help="also write the results as JSON here")
    bench.add_argument("--quick", action="store_true", help="fewer steps (a smoke test)")
    bench.set_defaults(func=_cmd_bench)

    train = sub.add_parser("train", help="train Double DQN on a map (Sec. IV-A)")
    train.add_argument("--reward", choices=REWARD_CHOICES, default="extrinsic",
                       help="extrinsic, curiosity (the paper's), coverage (Eq. 8 + the m² each "
                            "step gains) or curiosity+coverage (default extrinsic)")
    train.add_argument("--map", default="map1", help="built-in map name or YAML path")
    train.add_argument("--episodes", type=arguments.positive_int, help="default: the preset's (1000)")
    train.add_argument("--seed", type=arguments.seed, default=0, help="0 to 2**32 - 1 (default 0)")
    train.add_argument("--out", required=True, help="run folder: log.csv, best.pt, last.pt")
    train.add_argument("--quick", action="store_true", help="the quick preset (tests, labs)")
    train.add_argument("--scale", type=float, help="curiosity scale (default: CuriosityConfig's)")
    train.add_argument("--overwrite", action="store_true", help="replace a run in --out")
    train.add_argument("--resume", action="store_true", help="continue the run in --out")
    train.add_argument("--rrd", metavar="PATH", help="write a Rerun recording here")
    train.add_argument("--record-every", type=arguments.non_negative_int, default=50, metavar="N",
                       help="per-step data every N episodes in the recording, 0: never (curves "
                            "always; default 50)")
    train.add_argument("--sim", choices=SIMS, help="the world it trains in: pybullet (the kit's "
                       "physics, the default where it imports) or twin (the numba twin)")
    train.set_defaults(func=_cmd_train)

    evaluate = sub.add_parser("evaluate", help="run a saved policy greedily on a map")
    evaluate.add_argument("--policy", required=True, help="best.pt or last.pt of a run")
    evaluate.add_argument("--map", default="map2")
    evaluate.add_argument("--episodes", type=arguments.positive_int, default=10)
    evaluate.add_argument("--seed", type=arguments.seed, default=0,
                          help="the policy's own randomness, 0 to 2**32 - 1 (default 0)")
    evaluate.add_argument("--out", help="folder for test.csv")
    evaluate.add_argument("--quick", action="store_true", help="the quick preset's episode length")
    evaluate.add_argument("--rrd", metavar="PATH", help="write a Rerun recording here")
    evaluate.add_argument("--sim", choices=SIMS, help="the world it is tested in: pybullet (the "
                          "default where it imports) or twin")
    evaluate.set_defaults(func=_cmd_evaluate)

    rep = sub.add_parser("reproduce", help="the paper: both rewards on Map-1, tests on Map-2")
    rep.add_argument("--quick", action="store_true", help="the quick preset (minutes)")
    rep.add_argument("--seeds", type=arguments.seeds, default=list(range(10)),
                     help="training seeds of each reward, e.g. 0,1,2 or 0-9 (default 0-9)")
    rep.add_argument("--episodes", type=arguments.positive_int, help="default: the preset's")
    rep.add_argument("--out", default="runs/reproduce")
    rep.add_argument("--jobs", type=arguments.positive_int, help="parallel processes (default: one per core)")
    rep.add_argument("--overwrite", action="store_true")
    rep.add_argument("--resume", action="store_true")
    rep.add_argument("--rrd", metavar="PATH", help="where to write the Map-2 test recording")
    rep.add_argument("--no-rrd", action="store_true", help="write no recording")
    rep.add_argument("--maps", type=arguments.names, default=list(TEST_MAPS),
                     help=f"test maps (default: {','.join(TEST_MAPS)})")
    rep.add_argument("--baselines", type=arguments.names, default=list(BASELINE_NAMES),
                     help=f"baselines tested beside the learned policies, or 'none' "
                          f"(default: {','.join(BASELINE_NAMES)})")
    rep.add_argument("--executor", "--backend", dest="executor", choices=EXECUTORS, default="local",
                     help="where the runs execute: a local process pool (default) or Ray "
                          "(pip install -e '.[ray]'); --backend is its old name")
    rep.add_argument("--address", metavar="ADDR",
                     help="with --executor ray: a Ray cluster's head (host:port, ray://host:port "
                          "or auto); default: a Ray started on this machine")
    rep.add_argument("--train-sim", choices=SIMS, help="the world the runs train in: twin "
                     "(the default) or pybullet")
    rep.add_argument("--test-sim", choices=SIMS, help="the world the policies and baselines are "
                     "tested in (default: pybullet where it imports, else twin)")
    rep.set_defaults(func=_cmd_reproduce)

    cmp_ = sub.add_parser("compare", help="policies from the same fixed starts, with intervals")
    cmp_.add_argument("--policies", type=arguments.names, required=True,
                      help="baselines (random,spin,reflex,wall,frontier), .pt files or folders of "
                           "runs, comma-separated; any of them ending '+veto' runs behind the "
                           "frontier explorer's safety veto (results/explorer+veto)")
    cmp_.add_argument("--maps", type=arguments.names, default=["map2"], help="e.g. map2,real/tb3_sandbox,PATH.yaml")
    cmp_.add_argument("--episodes", type=arguments.positive_int, default=50,
                      help="the first N starts of each map's start set (default 50)")
    cmp_.add_argument("--out", help="folder for compare.md, .csv, .json and the figures")
    cmp_.add_argument("--jobs", type=arguments.positive_int, help="parallel processes (default: one per core)")
    cmp_.add_argument("--quick", action="store_true", help="the quick preset's episode length")
    cmp_.add_argument("--sim", choices=SIMS, help="the world the policies run in: pybullet (the "
                      "default where it imports) or twin")
    cmp_.set_defaults(func=_cmd_compare)

    stu = sub.add_parser("study", help="six curiosity/coverage arms x N seeds, with intervals")
    stu.add_argument("--quick", action="store_true",
                     help="every arm for 240 env steps, 2 seeds (a smoke test, minutes)")
    stu.add_argument("--seeds", type=arguments.seeds, help="seeds of each arm (default 0-9; --quick 0,1)")
    stu.add_argument("--preset", choices=("study", "paper"), default="study",
                     help="study (default): 20,000 env steps per run for every arm, epsilon "
                          "decayed over the first 6,000; paper: the paper's 1,000 episodes, "
                          "decayed over 300")
    stu.add_argument("--episodes", type=arguments.positive_int,
                     help="the most episodes per run (default: the preset's; the study and "
                          "--quick presets train a budget of env steps, which fewer episodes "
                          "may not reach)")
    stu.add_argument("--arms", type=arguments.names, default=list(STUDY_ARMS),
                     help=f"arms (default: {','.join(STUDY_ARMS)}; extrinsic is required)")
    stu.add_argument("--out", default="runs/study")
    stu.add_argument("--jobs", type=arguments.positive_int, help="parallel processes (default: one per core)")
    stu.add_argument("--overwrite", action="store_true", help="train every run anew")
    stu.add_argument("--maps", type=arguments.names, default=list(TEST_MAPS),
                     help=f"test maps (default: {','.join(TEST_MAPS)})")
    stu.add_argument("--baselines", type=arguments.names, default=["reflex", "frontier"],
                     help="baselines the arms are compared with (default: reflex,frontier)")
    stu.add_argument("--executor", "--backend", dest="executor", choices=EXECUTORS, default="local",
                     help="where the runs execute: a local process pool (default) or Ray; "
                          "--backend is its old name")
    stu.add_argument("--address", metavar="ADDR", help="with --executor ray: a Ray cluster's head")
    stu.set_defaults(func=_cmd_study)

    base = sub.add_parser("baseline", help="a random policy's episode steps and explored area")
    base.add_argument("--map", default="map1")
    base.add_argument("--episodes", type=arguments.positive_int, default=100)
    base.add_argument("--seed", type=arguments.seed, default=0, help="0 to 2**32 - 1 (default 0)")
    base.add_argument("--random-start", action="store_true", help="random free start poses")
    base.set_defaults(func=_cmd_baseline)

    snap = sub.add_parser("snapshot", help="one episode of a .rrd recording as a PNG or GIF")
    snap.add_argument("rrd", help="a recording, e.g. results/test_map2.rrd")
    snap.add_argument("--out", required=True, help="the picture: NAME.png, or NAME.gif (frames over steps)")
    snap.add_argument("--episode", type=arguments.non_negative_int, help="default: the first logged episode")
    snap.add_argument("--roots", type=arguments.names, help="roots to draw, e.g. curiosity,extrinsic (default: all)")
    snap.add_argument("--frames", type=arguments.positive_int, default=40, help="GIF frames (default 40)")
    snap.set_defaults(func=_cmd_snapshot)

    demo = sub.add_parser("demo", help="random driving on a map, printing the explored area")
    demo.add_argument("--map", default="map1", help="built-in map name or YAML path")
    demo.add_argument("--episodes", type=arguments.positive_int, default=3)
    demo.add_argument("--seed", type=arguments.seed, default=0, help="0 to 2**32 - 1 (default 0)")
    demo.set_defaults(func=_cmd_demo)

    cli_worlds.add_parsers(sub, TEST_MAPS, BASELINE_NAMES)
    cli_grade.add_parsers(sub)
    cli_course.add_parsers(sub)
    cli_explorer.add_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    from explore_kit.store.lock import FolderInUseError

    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args.argv = argv
    try:
        return args.func(args)
    except (ValueError, FolderInUseError) as err:
        print(f"explore-kit {args.command}: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a read-only --out, a full disk, a folder where a file should be
        # The kit's own errors (a missing map or policy) are sentences; the OS's get one.
        message = str(err) if err.errno is None else arguments.os_error_message(err, args)
        print(f"explore-kit {args.command}: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"explore-kit {args.command}: interrupted.", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
