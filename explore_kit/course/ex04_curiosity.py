"""The checks of notebooks/04_curiosity.ipynb's exercises (`check_ex_04_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`."""

from __future__ import annotations

import functools
from typing import Callable

import numpy as np
import torch

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, check_prediction, is_int, is_number, wrong
from explore_kit.evaluate import intervals
from explore_kit.learn.curiosity import prediction_error


@exercise_check
def check_ex_04_1(my_mse: Callable, my_signed: Callable, pred, target, seed: int = 0):
    """Both forms of Eq. 9 in numpy, against `curiosity.prediction_error`."""
    rng = np.random.default_rng(seed)
    pairs = [(np.asarray(pred, dtype=np.float32), np.asarray(target, dtype=np.float32)),
             (rng.random(200, dtype=np.float32), rng.random(200, dtype=np.float32))]
    for p, t in pairs:
        for name, fn, error in (("my_eq9_mse", my_mse, "mse"), ("my_eq9_signed", my_signed, "signed")):
            got = fn(p, t)
            if got is None:
                return False, NOT_DONE
            expected = float(prediction_error(torch.from_numpy(p), torch.from_numpy(t), error))
            if not is_number(got):
                return False, f"{name} gives {got!r}, not a number"
            if not np.isclose(got, expected, rtol=1e-4, atol=1e-7):
                return wrong(f"{name} gives {got:.6f}, which is not Eq. 9 ({error}) on "
                             + ("the notebook's transition" if p is pairs[0][0] else "a random transition"),
                             hint=("mse: the mean over the 200 beams of (pred - target) squared; signed: "
                                   "the sum over the beams of (pred - target), divided by the number of beams"),
                             answer=("np.mean((pred - target) ** 2) and np.sum(pred - target) / len(target)"))
    return True, "both forms agree with prediction_error on two transitions"


@exercise_check
def check_ex_04_2(bad_pred, next_obs):
    """A prediction with squared error >= 0.04 whose signed Eq. 9 is 0."""
    if bad_pred is None:
        return False, NOT_DONE
    bad = torch.as_tensor(bad_pred, dtype=torch.float32)
    target = torch.as_tensor(next_obs, dtype=torch.float32)
    if bad.shape != target.shape:
        return False, f"bad_pred has shape {tuple(bad.shape)}; it needs {tuple(target.shape)} ranges"
    if not bool(torch.isfinite(bad).all()):
        return False, "bad_pred holds NaN or infinite ranges: a prediction is 200 finite numbers"
    mse, signed = float(prediction_error(bad, target, "mse")), float(prediction_error(bad, target, "signed"))
    answer = "next_obs + 0.2 * torch.where(torch.arange(200) < 100, 1.0, -1.0): +0.2 on half the beams, -0.2 on the others"
    if mse < 0.04 - 1e-6:
        return wrong(f"its squared error is {mse:.4f}: not wrong enough (at least 0.04)",
                     hint="be 0.2 off on every beam, too far on some and too short on as many others", answer=answer)
    if abs(signed) >= 1e-5:
        return wrong(f"its signed error is {signed:+.5f}, not 0",
                     hint="the signed errors must cancel: as much too far on some beams as too short on others",
                     answer=answer)
    return True, f"squared error {mse:.3f}, signed {signed:+.1e}: Eq. 9 as printed calls it perfect"


@exercise_check
def check_ex_04_3(answer, ratios: dict):
    """"grows", "shrinks" or "not decided": the trend of the Map-2 / familiar error ratio from the
    smallest to the largest memory, from the paired difference over seeds (`ratio_trend`)."""
    sizes = sorted(ratios)
    small, large = float(np.mean(ratios[sizes[0]])), float(np.mean(ratios[sizes[-1]]))
    verdict = check_prediction(answer, ("grows", "shrinks", "not decided"), ratio_trend(ratios), "the ratio",
                               hint=(f"the ratio with {sizes[0]} transitions minus the ratio with {sizes[-1]}, "
                                     f"seed by seed: its interval over seeds (ratio_trend_line) decides, "
                                     f"from at least intervals.MIN_PAIRED_SAMPLES seeds"))
    if verdict[0]:
        return True, f"{ratio_trend(ratios)}: {small:.1f}x with {sizes[0]} transitions, {large:.1f}x with {sizes[-1]} (mean over seeds)"
    return verdict


def _paired_verdict(first, second, fmt: str = ".4f") -> tuple[str, str]:
    """(word, numbers): the paired difference first - second over seeds with its 95 % interval
    (`intervals.difference_ci`); word is "first", "second", "not decided" or, from fewer than
    intervals.MIN_PAIRED_SAMPLES seeds, `intervals.too_few`'s sentence; numbers is
    "+0.0104 [+0.0093, +0.0115] over 10 seeds" (`fmt` formats them)."""
    a, b = np.asarray(first, dtype=float).ravel(), np.asarray(second, dtype=float).ravel()
    diff, lo, hi = intervals.difference_ci(a, b, paired=True)
    n = int(a.size)
    word = intervals.too_few(n) or (("first" if diff > 0 else "second") if intervals.decided(lo, hi) else "not decided")
    return word, f"{diff:+{fmt}} [{lo:+{fmt}}, {hi:+{fmt}}] over {n} seeds"


def held_out_verdict(map2_error, unseen_error) -> str:
    """"map2", "unseen_map1" or "not decided": which held-out set the forward model errs more
    on, from the 95 % interval of the paired difference over seeds; "not decided" also from
    fewer than intervals.MIN_PAIRED_SAMPLES seeds (`held_out_comparison` says which)."""
    word, _ = _paired_verdict(map2_error, unseen_error)
    return {"first": "map2", "second": "unseen_map1"}.get(word, "not decided")


def held_out_comparison(map2_error, unseen_error) -> str:
    """One line: Map-2 minus Map-1-east error (mse, (range / 5 m)²) over seeds, its interval and
    the verdict, or "too few to decide (n = 3 paired samples; 10 needed)"."""
    word, numbers = _paired_verdict(map2_error, unseen_error)
    said = {"first": "Map-2 earns more", "second": "Map-1 east earns more"}.get(word, word)
    return f"Map-2 − Map-1 east: {numbers} → {said}"


@exercise_check
def check_ex_04_4(answer, map2_error, unseen_error):
    """Which held-out set earns more curiosity at the end, with intervals over seeds: a guess is
    not rewarded where the interval (or the number of seeds) cannot decide."""
    measured = held_out_verdict(map2_error, unseen_error)
    return check_prediction(answer, ("map2", "unseen_map1", "not decided"), measured,
                            "the interval over seeds says",
                            hint=("the 95 % interval of the paired difference over seeds (intervals.difference_ci), "
                                  "from at least intervals.MIN_PAIRED_SAMPLES seeds: if it holds 0 or rests on "
                                  "fewer seeds nothing is decided, else its sign says which set"))


# --- what the notebook's sections share, memoised so that each section can bind it again -------
# The experiment of sections 3 to 5 (random driving, forward models) lives here so that a later
# section can bind its results again by a call that costs nothing the second time. Results are
# shared: treat them as read-only.

X_WEST_M, X_EAST_M = 6.0, 7.0
"""Familiar transitions: the robot's centre at x < 6 m before and after the step; held out: x > 7 m
(Map-1 is 12 m wide), so no familiar pose lies within 1 m of a held-out one."""

REGIONS = {"west": lambda x: x < X_WEST_M, "east": lambda x: x > X_EAST_M, "all": lambda x: True}

EVAL_EVERY = 25
"""Adam steps between two measurements of the forward model's error in the first run."""


def _paper():
    from explore_kit import config

    return config.paper()


def collect(map_name: str, n: int, seed: int, region: str = "all"):
    """n transitions of uniformly random driving (the paper's env, `config.paper()`) on `map_name`
    inside `region` ("west", "east", "all"): a ReplayBuffer and the poses' x [m] before and after
    each step. An episode starts at a random free pose inside the region and stops being
    recorded when the robot leaves it."""
    from explore_kit.learn import train
    from explore_kit.learn.replay import ReplayBuffer

    if region not in REGIONS:
        raise ValueError(f"Unknown region {region!r}: use 'west', 'east' or 'all'.")
    if not is_int(n) or n < 1:
        raise ValueError(f"n must be an int >= 1, not {n!r}.")
    cfg = _paper()
    inside, rng = REGIONS[region], np.random.default_rng(seed)
    memory = ReplayBuffer(n, cfg.env.n_beams, np.random.default_rng(seed + 1))
    xs, episodes = [], 0                                      # x of the pose before and after each step
    env = train.make_env(map_name, cfg)
    while len(memory) < n:
        pose = env.map.sample_free_pose(rng, cfg.env.start_clearance_m)
        if not inside(pose[0]):
            continue
        obs, info = env.reset(options={"pose": tuple(pose)})
        episodes += 1
        done = False
        while not done and len(memory) < n:
            action = int(rng.integers(3))
            before = env.pose[0]
            next_obs, reward, terminated, truncated, info = env.step(action)
            if not inside(info["pose"][0]):
                break                                         # left the region: stop recording
            memory.add(obs, action, reward, next_obs, terminated)
            xs.extend((before, info["pose"][0]))
            obs, done = next_obs, terminated or truncated
    env.close()
    print(f"{map_name} ({region}): {n} transitions from {episodes} random episodes")
    return memory, np.array(xs)


@functools.lru_cache(maxsize=16)
def transition_sets(seed: int, pool: int, held_out: int) -> dict:
    """The data of one seed: "pool", `pool` familiar transitions (Map-1 west, seed), with
    "pool_x" [m]; "unseen_map1", `held_out` of Map-1 east (seed + 100), with "unseen_x"; "map2",
    `held_out` anywhere on Map-2 (seed + 200). Buffers, to be read with `.stored()` and
    `.head()`. Memoised by arguments (5 s for 5,000 + 300 + 300 in pybullet)."""
    pool_memory, pool_x = collect("map1", pool, seed=seed, region="west")
    unseen, unseen_x = collect("map1", held_out, seed=seed + 100, region="east")
    map2, _ = collect("map2", held_out, seed=seed + 200)
    return {"pool": pool_memory, "pool_x": pool_x, "unseen_map1": unseen, "unseen_x": unseen_x, "map2": map2}


def evaluation_sets(data: dict, memory) -> dict:
    """{"familiar", "unseen_map1", "map2"}: Batches to score, the memory itself and both held-out sets."""
    return {"familiar": memory.stored(), "unseen_map1": data["unseen_map1"].stored(), "map2": data["map2"].stored()}


@torch.no_grad()
def mean_reward(curiosity, batch, error: str) -> float:
    """Mean R_intrinsic of a Batch of transitions (Eq. 9 in the form `error`, "mse" or "signed"),
    before scaling: (range / 5 m)² for mse."""
    return float(prediction_error(curiosity.model(batch.obs, batch.action), batch.next_obs, error).mean())


def train_forward_model(memory, updates: int, sets: dict, seed: int = 0, every: int = EVAL_EVERY):
    """A fresh Curiosity (`config.paper()`'s forward model, `seed`) trained for `updates` Adam
    steps on minibatches of `memory`, as during DDQN training; its mean reward on each Batch of
    `sets`, in both forms, every `every` steps: (curiosity, history), history = {"step": [...],
    (set, "mse"): [...], (set, "signed"): [...]}."""
    from explore_kit.learn.curiosity import Curiosity

    if not is_int(updates) or updates < 1 or not is_int(every) or every < 1:
        raise ValueError(f"updates and every must be ints >= 1, not {updates!r} and {every!r}.")
    cfg = _paper()
    curiosity = Curiosity(cfg.curiosity, obs_dim=cfg.env.n_beams, seed=seed)
    history = {"step": [], **{(name, error): [] for name in sets for error in ("mse", "signed")}}
    for step in range(updates + 1):
        if step % every == 0 or step == updates:
            history["step"].append(step)
            for name, batch in sets.items():
                for error in ("mse", "signed"):
                    history[(name, error)].append(mean_reward(curiosity, batch, error))
        if step < updates:
            curiosity.update(memory.sample(cfg.agent.batch_size))
    return curiosity, history


@functools.lru_cache(maxsize=8)
def first_run(seed: int, memory: int, updates: int, pool: int, held_out: int):
    """Section 3's run: the forward model trained on the first `memory` transitions of seed's
    pool (`transition_sets`), measured every EVAL_EVERY steps: (curiosity, history, sets).
    Memoised by arguments."""
    data = transition_sets(seed, pool, held_out)
    familiar = data["pool"].head(memory, np.random.default_rng(seed))
    sets = evaluation_sets(data, familiar)
    curiosity, history = train_forward_model(familiar, updates, sets, seed=seed)
    return curiosity, history, sets


@functools.lru_cache(maxsize=8)
def memory_sweep(sizes: tuple, seeds: tuple, updates: int, pool: int, held_out: int, data_seed: int | None = None):
    """Section 5's sweep: {(size, seed): {set: mean squared error at the end}} of a forward model
    trained `updates` steps on the first `size` transitions of a pool, per seed. `data_seed`:
    every seed uses that seed's data (quick mode); None: each seed records its own. Memoised."""
    end_error = {}
    for seed in seeds:
        data = transition_sets(seed if data_seed is None else data_seed, pool, held_out)
        for size in sizes:
            memory = data["pool"].head(size, np.random.default_rng(seed))
            _, h = train_forward_model(memory, updates, evaluation_sets(data, memory), seed=seed, every=updates)
            end_error[size, seed] = {name: h[(name, "mse")][-1] for name in ("familiar", "unseen_map1", "map2")}
    return end_error


def ratios_of(end_error: dict) -> dict:
    """{"map2" | "unseen_map1": {size: [held-out error / familiar error, per seed]}} of a sweep."""
    sizes = sorted({size for size, _ in end_error})
    seeds = sorted({seed for _, seed in end_error})
    return {name: {size: [end_error[size, s][name] / end_error[size, s]["familiar"] for s in seeds] for size in sizes}
            for name in ("map2", "unseen_map1")}


def ratio_trend(ratios: dict) -> str:
    """"shrinks", "grows" or "not decided": does the Map-2 / familiar ratio of a sweep fall from
    the smallest memory to the largest, from the paired difference over seeds (95 % interval,
    at least intervals.MIN_PAIRED_SAMPLES seeds)?"""
    sizes = sorted(ratios)
    word, _ = _paired_verdict(ratios[sizes[0]], ratios[sizes[-1]])
    return {"first": "shrinks", "second": "grows"}.get(word, "not decided")


def ratio_trend_line(ratios: dict, name: str = "Map-2") -> str:
    """One line: the `name` / familiar ratio with the smallest memory minus with the largest, over
    seeds, its interval and the verdict ("shrinks", "grows", "not decided", "too few ...")."""
    sizes = sorted(ratios)
    word, numbers = _paired_verdict(ratios[sizes[0]], ratios[sizes[-1]], ".2f")
    said = {"first": "the ratio shrinks", "second": "the ratio grows"}.get(word, word)
    return f"{name} / familiar, {sizes[0]} minus {sizes[-1]} transitions: {numbers} → {said}"
