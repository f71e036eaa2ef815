"""Every exercise check of the notebooks can fail: fed trivial and nonsense answers (the
unchanged stub, `return 1`, a constant, a constant policy, the right quantity in the wrong form,
a reward that pays for where the robot is) it fails, fed the reference answer it passes; a
failed try never shows the right answer, which only `show_answer` prints.
The checks live in explore_kit/course/exercises.py; the notebooks call them with their own data,
these tests with small hand-made data of the same shape."""

import math

import numpy as np

from explore_kit.world.map_view import crop_cell_of
import pytest
import torch

from explore_kit.course import exercises as ex
from explore_kit.course.ex03_double_dqn import BufferArrays
from explore_kit.world import sim
from explore_kit.config import CuriosityConfig, EnvConfig
from explore_kit.world.env import ExploreEnv
from explore_kit.world.maps import load_map
from explore_kit.learn.rnd import RND


def stub(*args, **kwargs):
    raise NotImplementedError("Exercise: your code here")


def stub_none(*args, **kwargs):   # 04's stubs return None
    return None


def one(*args, **kwargs):
    return 1


def zero(*args, **kwargs):
    return 0


# --- the answers of the reference notebooks ----------------------------------------------------


def ref_turn(wheel_speed_rad_s, wheel_radius_m, wheel_separation_m, control_period_s):
    return math.degrees(wheel_radius_m * wheel_speed_rad_s / wheel_separation_m * control_period_s)


def ref_reflex(obs):
    return 1 if obs[80:120].min() < 0.15 else 0


def ref_discounted_return(rewards, gamma):
    return sum(gamma**k * r for k, r in enumerate(rewards))


def make_ref_r_explore():
    last_area = [0.0]

    def r_explore(info):
        if info["step"] == 1:
            last_area[0] = 0.0
        gain = info["coverage_m2"] - last_area[0]
        last_area[0] = info["coverage_m2"]
        return gain - (100.0 if info["collided"] else 0.0)
    return r_explore


def ref_target_gap(q_online_next, q_target_next):
    q_online_next, q_target_next = np.asarray(q_online_next), np.asarray(q_target_next)
    picked = q_target_next[np.arange(len(q_online_next)), q_online_next.argmax(axis=1)]
    return q_target_next.max(axis=1) - picked


# 03's core (Exercises 5-7): the Double DQN target, a replay memory and epsilon-greedy, right and wrong

def ref_td_target(q_online_next, q_target_next, reward, done, gamma):
    rows = np.arange(len(reward))
    return reward + gamma * (1 - done) * q_target_next[rows, q_online_next.argmax(axis=1)]


def _picked(q_pick, q_value):
    return q_value[np.arange(len(q_pick)), q_pick.argmax(axis=1)]


class RefBuffer03(BufferArrays):
    def add(self, obs, action, reward, next_obs, terminated):
        i = self.next_index
        self.obs[i], self.action[i], self.reward[i] = obs, action, reward
        self.next_obs[i], self.done[i] = next_obs, float(terminated)
        self.next_index = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size):
        return self.batch(self.rng.integers(0, self.size, size=batch_size))


class StubBuffer03(BufferArrays):
    def add(self, *args):
        raise NotImplementedError

    def sample(self, batch_size):
        raise NotImplementedError


class KeepsTheOldest(RefBuffer03):        # stops writing once full
    def add(self, *transition):
        if self.size < self.capacity:
            super().add(*transition)


class OverwritesTheLastSlot(RefBuffer03):  # once full, always replaces the same slot
    def add(self, *transition):
        if self.size == self.capacity:
            self.next_index = self.capacity - 1
        super().add(*transition)


class SizeNeverGrows(RefBuffer03):         # forgets how many it holds
    def add(self, *transition):
        super().add(*transition)
        self.size = 1


def buffer_sampling(draw):
    """RefBuffer03 with sample(batch_size) = self.batch(draw(self, batch_size))."""
    return type("Sampling", (RefBuffer03,), {"sample": lambda self, b: self.batch(draw(self, b))})


class Rolling:
    """A fixed rolling pattern of consecutive rows, no rng."""
    def __init__(self):
        self.k = 0

    def __call__(self, buf, b):
        self.k += b
        return (self.k + np.arange(b)) % buf.size


def ref_epsilon_greedy(q_values, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q_values)))
    return int(np.argmax(q_values))


def explores_the_others(q_values, epsilon, rng):   # the random action is never the greedy one
    greedy = int(np.argmax(q_values))
    if rng.random() < epsilon:
        return int(rng.choice([a for a in range(len(q_values)) if a != greedy]))
    return greedy


def ref_mse(pred, target):
    return float(np.mean((pred - target) ** 2))


def ref_signed(pred, target):
    return float(np.sum(pred - target) / len(target))


def kit_turn(wheel_speed_rad_s, wheel_radius_m, wheel_separation_m, control_period_s):
    """The right formula with the kit's robot written in: passes at the kit's geometry only."""
    return ref_turn(wheel_speed_rad_s, 0.0975, 0.33, 0.1)


def ref_plus_position():
    """The reference reward and a little pay for where the robot is (x): a position reward."""
    reward = make_ref_r_explore()
    return lambda info: reward(info) - 1e-3 * info["pose"][0]


def random_policy():
    rng = np.random.default_rng(0)
    return lambda obs: int(rng.integers(3))


# --- hand-made data ---------------------------------------------------------------------------


def rows(values, key="steps", **extra):
    return [{key: v, **extra} for v in values]


def hand_env(drive):
    env = ExploreEnv("map1")
    obs, _ = env.reset(seed=0)
    done = drive is None
    while not done:
        obs, _, terminated, truncated, _ = env.step(drive(obs))
        done = terminated or truncated
    return env


TRAIN_RUNS = {  # two seeds per reward; steps and returns of a few training episodes
    "curiosity": [[{"steps": 40, "return_extrinsic": -100.0}, {"steps": 400, "return_extrinsic": 0.0}],
                  [{"steps": 120, "return_extrinsic": -100.0}, {"steps": 90, "return_extrinsic": -100.0}]],
    "extrinsic": [[{"steps": 130, "return_extrinsic": -100.0}, {"steps": 60, "return_extrinsic": -100.0}],
                  [{"steps": 400, "return_extrinsic": 0.0}, {"steps": 400, "return_extrinsic": 0.0}]],
}
TEST_RUNS = {"curiosity": [[{"steps": 400, "explored_m2": 20.0}, {"steps": 30, "explored_m2": 6.0}]],
             "extrinsic": [[{"steps": 400, "explored_m2": 12.0}, {"steps": 200, "explored_m2": 18.0}]]}
BASELINES = ("random", "spin", "reflex", "wall", "frontier")
REPORT = {
    "rows": [{"map": "real/tb3_sandbox", "policy": p, "explored_m2_mean": m}
             for p, m in zip(BASELINES + ("curiosity",), (10.4, 12.5, 16.0, 16.6, 15.9, 14.0))],
    "comparisons": [{"map": "real/tb3_sandbox", "a": "curiosity", "b": b, "diff_m2": d,
                     "diff_ci_low": d - 2.5, "diff_ci_high": d + 2.5, "decided": abs(d) > 2.5}
                    for b, d in (("wall", -2.0), ("reflex", -3.0), ("frontier", -1.9))],
}
VALIDATION = [{"episode": 9, "explored_m2_mean": 3.0}, {"episode": 19, "explored_m2_mean": 5.5},
              {"episode": 29, "explored_m2_mean": 4.0}]
RANDOM_MAP1_STEPS = 51.5
GAMMA = 0.99
EPISODE = [0.0] * 41 + [-100.0]


def turn_context():
    env_cfg = EnvConfig()
    robot = sim.read_robot_spec(sim.robot_urdf_path(env_cfg.robot_urdf))
    return robot, env_cfg, ex.measured_turn_deg(env_cfg.wheel_speed_rad_s)


NEXT_OBS = torch.from_numpy(np.random.default_rng(3).uniform(0.3, 0.7, 200).astype(np.float32))
PRED = torch.from_numpy(np.random.default_rng(4).uniform(0.0, 1.0, 200).astype(np.float32))
HALVES = 0.2 * torch.where(torch.arange(200) < 100, 1.0, -1.0)
ZIGZAG = 0.1 * torch.where(torch.arange(200) % 2 == 0, 1.0, -1.0)


SCANS = np.random.default_rng(5).uniform(0.1, 1.0, (16, 200)).astype(np.float32)
STUDY_TABLE = [{"map": "map2", "arm": a, "iqm_m2": m, "diff_over_reflex": [d, d - 2.0, d + 2.0],
                "decided_over_reflex": abs(d) > 2.0}
               for a, m, d in (("extrinsic", 20.0, -7.0), ("rnd", 24.0, -3.0), ("coverage", 26.5, -0.9))]
STUDY_TABLE.append({"map": "real/depot", "arm": "rnd", "iqm_m2": 40.0, "diff_over_reflex": [9.0, 8.0, 10.0],
                    "decided_over_reflex": True})


def ref_rnd_reward(f_out, g_out):
    return ((f_out - g_out) ** 2).mean(axis=1)


RATIOS_10 = {200: [13.0, 14.1, 12.2, 12.9, 13.5, 14.0, 12.6, 13.1, 13.8, 12.4],      # 04 Ex 3: 10 seeds
             800: [1.2, 1.0, 1.4, 1.1, 1.3, 1.2, 1.0, 1.1, 1.3, 1.2],
             5000: [0.9, 0.8, 1.0, 0.9, 0.9, 0.8, 1.0, 0.9, 0.8, 1.0]}
HELD_OUT_10 = ([0.020, 0.021, 0.019, 0.022, 0.020, 0.018, 0.021, 0.020, 0.019, 0.021],   # 04 Ex 4: Map-2, Map-1 east
               [0.030, 0.031, 0.032, 0.029, 0.030, 0.033, 0.031, 0.030, 0.032, 0.031])

# (check, a function of an answer -> (passed, message), the reference answer, trivial answers)
CASES = {
    "00_1": (lambda a: ex.check_ex_00_1(a, "map1"), "map1", [None, 1, "map2", ["map1"]]),
    "00_2": (lambda a: ex.check_ex_00_2(a, [5.0, 4.0, 2.0]), 2, [None, 0, 1, -1, True, 2.0, 3]),
    "00_3": (lambda a: ex.check_ex_00_3(a, [100, 150, 40]), 2, [None, 0, 1, -1, 40]),
    "01_1": (lambda f: ex.check_ex_01_1(f, *turn_context()), ref_turn,
             [stub, one, lambda *a: 8.46, kit_turn, lambda w, r, s, dt: r * w / s * dt]),
    "01_2": (lambda a: ex.check_ex_01_2(a, np.linspace(-math.pi / 2, math.pi / 2, 200)), 99,
             [None, 0, 1, 99.0, True, -1, 200]),
    "01_3": (lambda f: ex.check_ex_01_3(f, RANDOM_MAP1_STEPS), ref_reflex,
             [stub, one, zero, lambda obs: 2, random_policy(), lambda obs: 1 + int(obs.argmin()) % 2]),
    "01_4": (lambda drive: ex.check_ex_01_4(hand_env(drive)), ref_reflex, [None, one, zero]),
    "02_1": (lambda f: ex.check_ex_02_1(f, EPISODE, GAMMA, GAMMA ** 41 * -100.0), ref_discounted_return,
             [stub, one, zero, lambda r, g: sum(r), lambda r, g: sum(g ** (k + 1) * x for k, x in enumerate(r)),
              lambda r, g: sum(g ** (len(r) - 1 - k) * x for k, x in enumerate(r)), lambda r, g: list(r)]),
    "02_2": (lambda a: ex.check_ex_02_2(a, GAMMA), 68, [None, 1, 0, 100, 68.0, -1, 69, True]),
    "02_3": (lambda a: ex.check_ex_02_3(a, {("map1", "map start"): 60.0, ("map1", "random starts"): 45.5,
                                            ("map2", "map start"): 70.0, ("map2", "random starts"): 40.0}),
             {"map1": 14.5, "map2": 30.0}, [None, {"map1": None, "map2": None}, {"map1": 1, "map2": 1},
                                            {"map1": -14.5, "map2": -30.0}, {"map1": 14.5}]),
    "02_4": (lambda f: ex.check_ex_02_4(f, ExploreEnv("map1")), make_ref_r_explore(),
             [stub, one, zero, lambda info: -100.0 if info["collided"] else 0.0,
              lambda info: info["pose"][0], lambda info: info["coverage_m2"], lambda info: info["coverage"],
              lambda info: -1.0, lambda info: info["step"], lambda info: -info["pose"][0], ref_plus_position()]),
    "03_3": (ex.check_ex_03_3, (4.94, -0.01), [None, (None, None), (1, 1), (4.94, 4.94), (-0.01, 4.94),
                                               4.94, ("4.94", "-0.01"), (5.94, 0.99)]),
    "03_1": (ex.check_ex_03_1, 3 / (2 * math.sqrt(math.pi)), [None, 1, 0, 0.5, float("nan"), "0.85", 3]),
    "03_2": (lambda a: ex.check_ex_03_2(a, "dqn"), "dqn", [None, 1, "double", "not decided", "DQN", "both"]),
    "03_4": (ex.check_ex_03_4, ref_target_gap,
             [stub, one, lambda a, b: np.zeros(len(a)), lambda a, b: np.max(b, 1) - np.max(a, 1),
              lambda a, b: np.max(a, 1) - a[np.arange(len(a)), a.argmax(1)],
              lambda a, b: np.abs(np.max(b, 1) - np.max(a, 1)), lambda a, b: float(ref_target_gap(a, b).mean())]),
    "03_5": (ex.check_ex_03_5, ref_td_target,
             [stub, stub_none, one, lambda a, b, r, d, g: np.zeros(len(r)), lambda a, b, r, d, g: r,
              lambda a, b, r, d, g: r + g * (1 - d) * b.max(axis=1),          # DQN, Eq. 6
              lambda a, b, r, d, g: r + g * (1 - d) * a.max(axis=1),          # online evaluates
              lambda a, b, r, d, g: r + g * _picked(a, b),                    # no (1 - done)
              lambda a, b, r, d, g: r + g * (1 - d) * _picked(b, a),          # roles swapped
              lambda a, b, r, d, g: r + (1 - d) * _picked(a, b),              # no gamma
              lambda a, b, r, d, g: float(np.mean(ref_td_target(a, b, r, d, g)))]),
    "03_6": (ex.check_ex_03_6, RefBuffer03,
             [StubBuffer03, KeepsTheOldest, OverwritesTheLastSlot, SizeNeverGrows,
              buffer_sampling(lambda s, b: np.arange(b) % s.size),                        # fixed rows
              buffer_sampling(Rolling()),                                                 # fixed pattern
              buffer_sampling(lambda s, b: np.random.default_rng(0).integers(0, s.size, b)),  # same batch
              buffer_sampling(lambda s, b: np.random.randint(0, s.size, b)),              # not its rng
              buffer_sampling(lambda s, b: s.rng.integers(0, s.capacity, b)),             # empty slots
              buffer_sampling(lambda s, b: s.rng.integers(0, max(s.size - 1, 1), b)),     # never the last
              buffer_sampling(lambda s, b: (s.next_index - 1 - np.arange(b)) % s.size)]), # newest only
    "03_7": (ex.check_ex_03_7, ref_epsilon_greedy,
             [stub, stub_none, zero, one, lambda q, e, rng: int(np.argmax(q)),            # never explores
              lambda q, e, rng: int(rng.integers(len(q))),                                # always explores
              lambda q, e, rng: ref_epsilon_greedy(q, 1 - e, rng),                        # the wrong epsilon
              lambda q, e, rng: ref_epsilon_greedy(q, e / 3, rng),
              explores_the_others, lambda q, e, rng: ref_epsilon_greedy(-np.asarray(q), e, rng),  # argmin
              lambda q, e, rng: float(ref_epsilon_greedy(q, e, rng)),
              lambda q, e, rng: ref_epsilon_greedy(q, e, np.random.default_rng())]),     # not its rng
    "04_1": (lambda fs: ex.check_ex_04_1(*fs, PRED, NEXT_OBS), (ref_mse, ref_signed),
             [(stub_none, stub_none), (stub, stub), (one, one), (ref_mse, lambda p, t: float(np.abs(p - t).mean())),
              (zero, zero), (ref_mse, zero), (lambda p, t: float(np.sum((p - t) ** 2)), ref_signed)]),
    "04_2": (lambda a: ex.check_ex_04_2(a, NEXT_OBS), NEXT_OBS + HALVES,
             [None, 1, torch.ones(200), NEXT_OBS.clone(), NEXT_OBS + ZIGZAG, torch.full((200,), float("nan")),
              NEXT_OBS + 0.2, torch.ones(100), NEXT_OBS + torch.where(torch.arange(200) < 100, float("inf"), -float("inf"))]),
    "04_3": (lambda a: ex.check_ex_04_3(a, RATIOS_10), "shrinks", [None, 1, "grows", "not decided", "Grows", "shrink"]),
    "04_4": (lambda a: ex.check_ex_04_4(a, *HELD_OUT_10), "unseen_map1",
             [None, 1, "map2", "not decided", "MAP2", "unseen"]),
    "05_1": (lambda a: ex.check_ex_05_1(a, TRAIN_RUNS), {"curiosity": 0.75, "extrinsic": 0.5},
             [None, {"curiosity": None, "extrinsic": None}, {"curiosity": 1, "extrinsic": 1},
              {"curiosity": 0, "extrinsic": 0}, {"curiosity": 3, "extrinsic": 2},
              {"curiosity": 0.5, "extrinsic": 0.75}, {"curiosity": 0.75}]),
    "05_2": (lambda a: ex.check_ex_05_2(a, TRAIN_RUNS, 150), 2, [None, 1, 0, 4, True, 2.0, -2]),
    "05_3": (lambda a: ex.check_ex_05_3(a, "identical"), "identical", [None, 1, "different", "similar", "same"]),
    "05_4": (lambda a: ex.check_ex_05_4(a, VALIDATION), 1.5, [None, 1, 0, 5.5, -1.5, float("nan"), "1.5"]),
    "06_1": (lambda a: ex.check_ex_06_1(a, {"best.pt": [1.0, 2.0], "best_paper.pt": [5.0, 6.0], "last.pt": [2.0, 3.0]}),
             "best_paper.pt", [None, 1, "best.pt", "last.pt", "best_paper"]),
    "06_2": (lambda a: ex.check_ex_06_2(a, TEST_RUNS),
             float(np.corrcoef([400, 30, 400, 200], [20.0, 6.0, 12.0, 18.0])[0, 1]),
             [None, 1, 0, np.corrcoef([400, 30, 400, 200], [20.0, 6.0, 12.0, 18.0]),
              -float(np.corrcoef([400, 30, 400, 200], [20.0, 6.0, 12.0, 18.0])[0, 1]), float("nan"), 2.0,
              float(np.corrcoef([400, 30], [20.0, 6.0])[0, 1])]),
    "06_3": (lambda a: ex.check_ex_06_3(a, REPORT, BASELINES), ("wall", False),
             [None, (None, None), (1, 1), ("reflex", True), ("wall", True), ("wall", "no"), ("wall", 0),
              ("frontier", False)]),
    "07_1": (lambda f: ex.check_ex_07_1(f, RND(CuriosityConfig(), seed=0), SCANS), ref_rnd_reward,
             [stub_none, stub, one, zero, lambda f, g: ((f - g) ** 2).sum(-1), lambda f, g: ((f - g) ** 2).mean(),
              lambda f, g: np.full(len(f), np.nan), lambda f, g: np.abs(f - g).mean(axis=1),
              lambda f, g: ((f - g) ** 2).mean(axis=0)]),
    "07_2": (ex.check_ex_07_2, lambda r, scale, gamma: scale * r / (1 - gamma),
             [stub_none, stub, lambda r, s, g: 1.0, lambda r, s, g: s * r, lambda r, s, g: r / (1 - g),
              lambda r, s, g: s * r / (1 - g) ** 2, lambda r, s, g: s * r * g / (1 - g), lambda r, s, g: math.inf]),
    "07_3": (lambda a: ex.check_ex_07_3(a, STUDY_TABLE), ("coverage", False),
             [None, (None, None), (1, 1), ("rnd", False), ("coverage", True), ("coverage", "False"),
              ("extrinsic", False), "coverage"]),
    "08_1": (ex.check_ex_08_1, crop_cell_of,
             [None, stub, lambda p, pose, s, k: (0, 0), lambda p, pose, s, k: None,
              lambda p, pose, s, k: crop_cell_of(p, (pose[0], pose[1], 0.0), s, k),
              lambda p, pose, s, k: (lambda c: c and (c[1], c[0]))(crop_cell_of(p, pose, s, k)),
              lambda p, pose, s, k: crop_cell_of(p, pose, s, 2 * k)]),
    "08_2": (ex.check_ex_08_2, lambda b, a, c, cell, p: (a - b) * cell - np.where(c, p, 0.0),
             [None, stub, lambda b, a, c, cell, p: 1.0, lambda b, a, c, cell, p: a * cell,
              lambda b, a, c, cell, p: (a - b) * cell, lambda b, a, c, cell, p: (a - b) * cell + np.where(c, p, 0.0),
              lambda b, a, c, cell, p: a - b - np.where(c, p, 0.0), lambda b, a, c, cell, p: np.zeros(len(a))]),
}
TRIVIAL = [(name, i) for name, (_, _, trivials) in CASES.items() for i in range(len(trivials))]


def test_every_check_in_the_library_is_tested():
    checks = {name[len("check_ex_"):] for name in dir(ex) if name.startswith("check_ex_")}
    assert checks == set(CASES)
    assert len(TRIVIAL) >= 2 * len(CASES)


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_reference_answer_passes(name):
    check, reference, _ = CASES[name]
    passed, message = check(reference)
    assert passed, f"{name}: the reference answer fails: {message}"


@pytest.mark.parametrize("name,i", TRIVIAL, ids=[f"{n}-trivial{i}" for n, i in TRIVIAL])
def test_a_trivial_answer_fails(name, i):
    check, _, trivials = CASES[name]
    passed, message = check(trivials[i])     # never raises, whatever the answer does
    assert passed is False, f"{name}: the trivial answer {trivials[i]!r} passes: {message}"
    assert message


def test_the_scoreboard_counts_and_never_raises(capsys):
    board = ex.Scoreboard("99", count=3)
    assert board.check(1, ex.check_ex_02_2, 68, GAMMA) is True
    assert board.check(2, ex.check_ex_02_1, stub, EPISODE, GAMMA, -1.0) is False
    assert board.report() == (1, 3)
    out = capsys.readouterr().out
    assert "99: 1 of 3 exercises passed" in out and "its check cell has not run" in out


def test_the_scoreboard_hints_from_the_second_try_and_shows_the_answer_only_on_request(capsys):
    board = ex.Scoreboard("98", count=1)
    assert board.check(1, ex.check_ex_03_2, "double", "dqn") is False
    first = capsys.readouterr().out
    assert "'dqn'" not in first and "hint" not in first
    board.check(1, ex.check_ex_03_2, "not decided", "dqn")
    second = capsys.readouterr().out
    assert "hint:" in second and "'dqn'" not in second and 'show_answer("98.1")' in second
    assert "'dqn'" in ex.show_answer("98.1")
    assert board.graded() == [{"number": 1, "passed": False, "attempted": True, "answer_shown": True,
                               "message": board.results[1].message}]


def test_an_unchanged_stub_is_not_attempted_and_a_crash_is():
    assert ex.check_ex_02_1(stub, EPISODE, GAMMA, -1.0).attempted is False
    assert ex.check_ex_02_2(None, GAMMA).attempted is False
    assert ex.check_ex_02_1(lambda r, g: 1 / 0, EPISODE, GAMMA, -1.0).attempted is True


def test_03_core_stubs_are_not_attempted():
    assert ex.check_ex_03_5(stub).attempted is False
    assert ex.check_ex_03_5(stub_none).attempted is False
    assert ex.check_ex_03_6(StubBuffer03).attempted is False
    assert ex.check_ex_03_7(stub_none).attempted is False


@pytest.mark.parametrize("name", ["03_5", "03_6", "03_7"])
def test_03_core_wrong_tries_never_show_the_answer(name):
    check, _, trivials = CASES[name]
    for answer in trivials:
        verdict = check(answer)
        assert not verdict.passed
        if verdict.answer is not None:
            assert verdict.answer not in verdict.message and verdict.answer not in (verdict.hint or "")


def test_show_answer_refuses_a_bad_name_in_one_sentence():
    with pytest.raises(ValueError, match="not an exercise name"):
        ex.show_answer("two")
    with pytest.raises(ValueError, match="no scoreboard of notebook '97'"):
        ex.show_answer("97.1")


def shown(value) -> list[str]:
    """How a reference answer would be written in a message: words as they are, numbers to
    2 and 4 decimals (ints of 10 and more as they are)."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, bool) or callable(value) or value is None:
        return []
    if isinstance(value, (tuple, list)):
        return [text for v in value for text in shown(v)]
    if isinstance(value, dict):
        return [text for v in value.values() for text in shown(v)]
    if isinstance(value, int):
        return [str(value)] if abs(value) >= 10 else []
    if isinstance(value, float):
        return [f"{value:.2f}", f"{value:.4f}"]
    return []


@pytest.mark.parametrize("name", sorted(n for n in CASES if shown(CASES[n][1])))
def test_a_wrong_try_never_shows_the_right_answer(name):
    """Every wrong try whose check keeps an answer for show_answer: its message holds none of it."""
    check, reference, trivials = CASES[name]
    for answer in trivials:
        verdict = check(answer)
        if verdict.answer is None:   # not a wrong try but an answer of the wrong form ("answer 'a' or 'b'")
            continue
        for text in shown(reference):
            if text in repr(answer):   # the message may quote the student's own answer
                continue
            assert text not in verdict.message, f"{name}: {answer!r} is told {text!r}: {verdict.message}"
        assert verdict.answer not in verdict.message


# --- the memoised helpers the notebooks' sections bind their data with (01, 02, 05, 07, 08) -----

from explore_kit.course import ex02_rl_loop as ex02  # noqa: E402


def test_02_random_episode_is_the_loop_of_section_1_and_is_memoised():
    env, rng = ExploreEnv("map1"), np.random.default_rng(1)
    env.reset(seed=1)
    by_hand, done = [], False
    while not done:
        _, reward, terminated, truncated, _ = env.step(int(rng.integers(3)))
        by_hand.append(reward)
        done = terminated or truncated
    rewards, ended = ex02.random_episode("map1", seed=1)
    assert list(rewards) == by_hand and ended == terminated
    assert ex02.random_episode("map1", seed=1)[0] is rewards
    with pytest.raises(ValueError, match="seed must be"):
        ex02.random_episode("map1", seed=-1)


def test_02_collision_returns_obey_the_recursion_of_eq_1():
    rewards = np.array([0.0] * 9 + [-100.0])
    g = ex02.collision_returns(10, True, GAMMA)
    assert np.allclose(g[:10], rewards + GAMMA * g[1:]) and g[9] == -100.0 and g[10] == 0.0
    assert not ex02.collision_returns(10, False, GAMMA).any()
    with pytest.raises(ValueError, match="gamma must be"):
        ex02.collision_returns(10, True, 1.0)


def test_02_random_baselines_and_their_stats():
    baseline = ex02.random_baselines(2)
    assert set(baseline) == {(m, p) for m in ("map1", "map2") for p in ex02.PROTOCOLS}
    assert all(len(rows) == 2 for rows in baseline.values()) and ex02.random_baselines(2) is baseline
    s = ex02.episode_stats([{"steps": 10, "coverage_m2": 2.0, "collided": True},
                            {"steps": 30, "coverage_m2": 4.0, "collided": False}])
    assert s == {"mean": 20.0, "median": 20.0, "max": 30, "area": 3.0, "collided": 0.5}
    with pytest.raises(ValueError, match="at least one"):
        ex02.episode_stats([])
    with pytest.raises(ValueError, match="episodes must be"):
        ex02.random_baselines(0)


from explore_kit.course import ex01_environment as ex01  # noqa: E402


def test_01_described_random_policy_reads_the_description_and_refuses_a_map_without_it():
    numbers = ex01.described_random_policy(load_map("map1"))
    assert set(numbers) == {"mean_steps", "median_steps", "max_steps", "explored_m2"}
    assert 0 < numbers["median_steps"] <= numbers["max_steps"] <= 400 and numbers["explored_m2"] > 0

    class Bare:
        name, description = "bare", "a map with no numbers"
    with pytest.raises(ValueError, match="states no random-policy numbers"):
        ex01.described_random_policy(Bare())


def test_01_hand_widget_is_one_per_map():
    from explore_kit.show import widgets

    assert widgets.shared_drive_by_hand("map1") is widgets.shared_drive_by_hand("map1")


def test_01_worlds_disagreeing_names_the_rows_where_a_measure_parts():
    agree = {m: {"agree": True} for m in ex01.MEASURES}
    table = {"rows": [{"map": "map1", "policy": "spin", **agree},
                      {"map": "map2", "policy": "reflex", **agree, "steps": {"agree": False}}]}
    assert ex01.worlds_disagreeing(table) == [("map2", "reflex")]
    with pytest.raises(ValueError, match="'rows' list"):
        ex01.worlds_disagreeing([])


from explore_kit.course import ex08_explorer as ex08  # noqa: E402


def test_08_equal_scans_gives_one_scan_and_two_observations_once():
    scans = ex08.equal_scans("map2", 20)
    n = scans["spec"].scan_ranges
    assert np.array_equal(scans["fresh"][:n], scans["again"][:n])
    assert not np.array_equal(scans["fresh"], scans["again"])
    assert scans["travelled"].grid.known_area_m2() > scans["fresh_view"].grid.known_area_m2()
    assert ex08.equal_scans("map2", 20) is scans
    with pytest.raises(ValueError, match="drive_steps must be"):
        ex08.equal_scans("map2", 0)


def test_08_paper_arms_against_keeps_only_the_paper_arms_against_the_baselines():
    rows = [{"map": "map2", "a": a, "b": b} for a, b in
            (("curiosity", "reflex"), ("extrinsic", "frontier"), ("curiosity", "random"), ("explorer", "reflex"))]
    rows.append({"map": "map1", "a": "extrinsic", "b": "reflex"})
    kept = ex08.paper_arms_against({"comparisons": rows}, "map2")
    assert [(r["a"], r["b"]) for r in kept] == [("curiosity", "reflex"), ("extrinsic", "frontier")]
    with pytest.raises(ValueError, match="'comparisons' list"):
        ex08.paper_arms_against({"rows": []})


from explore_kit.course import ex07_beyond_the_paper as ex07  # noqa: E402


def study_result(seeds, starts):
    return {"seeds": list(range(seeds)), "config": {"eval_episodes": starts}, "maps": ["map2", "real/depot"],
            "baselines": ["reflex"], "arms": ["extrinsic", "rnd", "coverage"], "table": STUDY_TABLE}


def test_07_finding_names_the_decided_arms_and_the_best_one():
    lines = ex07.finding(study_result(10, 20), "reflex")
    assert lines[0] == "- map2: decidedly ahead of reflex: no arm; the highest IQM, coverage, − reflex = -0.9 m² [-2.9, +1.1]"
    assert lines[1].startswith("- real/depot: decidedly ahead of reflex: rnd;")
    assert ex07.ahead_everywhere(study_result(10, 20), "reflex") == []
    with pytest.raises(ValueError, match="neither 'extrinsic' nor"):
        ex07.finding(study_result(10, 20), "frontier")


def test_07_no_verdict_from_fewer_than_ten_seeds_or_starts():
    for seeds, starts in ((2, 20), (10, 2)):
        result = study_result(seeds, starts)
        assert all("too few to decide" in line and "decidedly" not in line for line in ex07.finding(result, "reflex"))
        assert "too few to decide" in ex07.ahead_everywhere(result)
    assert ex07.too_few_to_decide(study_result(10, 10)) is None


# --- 00, 04 and 06: no verdict from fewer than 10 paired samples --------------------------------

from explore_kit.course import ex00_quickstart as ex00  # noqa: E402
from explore_kit.course import ex04_curiosity as ex04  # noqa: E402
from explore_kit.course import ex06_generalization as ex06  # noqa: E402
from explore_kit.evaluate import compare as compare_module  # noqa: E402
from explore_kit.experiments import notebook_runs  # noqa: E402
from explore_kit.evaluate.intervals import MIN_PAIRED_SAMPLES  # noqa: E402


def test_04_three_seeds_of_one_sign_decide_nothing_and_a_guess_is_not_rewarded():
    map2, unseen = HELD_OUT_10[0][:3], HELD_OUT_10[1][:3]     # Map-1 east higher in all three
    assert ex04.held_out_verdict(map2, unseen) == "not decided"
    assert ex04.held_out_comparison(map2, unseen).endswith("too few to decide (n = 3 paired samples; 10 needed)")
    assert not ex.check_ex_04_4("unseen_map1", map2, unseen).passed      # the sign of 3 seeds is a guess
    assert ex.check_ex_04_4("not decided", map2, unseen).passed
    few = {size: values[:3] for size, values in RATIOS_10.items()}
    assert ex04.ratio_trend(few) == "not decided" and not ex.check_ex_04_3("shrinks", few).passed
    assert ex.check_ex_04_3("not decided", few).passed
    assert ex04.ratio_trend(RATIOS_10) == "shrinks" and ex04.ratio_trend_line(RATIOS_10).endswith("the ratio shrinks")


def test_04_ten_seeds_whose_interval_holds_zero_are_not_decided():
    rng = np.random.default_rng(0)
    noise = rng.normal(0.02, 0.002, size=(2, 10))
    assert ex04.held_out_verdict(*noise) == "not decided"
    assert ex.check_ex_04_4("not decided", *noise).passed and not ex.check_ex_04_4("map2", *noise).passed


def test_04_memory_of_a_replay_buffer_and_the_forward_model_run():
    from explore_kit.learn.replay import ReplayBuffer

    memory = ReplayBuffer(50, 200, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    for _ in range(50):
        obs = rng.random(200, dtype=np.float32)
        memory.add(obs, int(rng.integers(3)), 0.0, np.clip(obs + 0.01, 0, 1), False)
    sets = {"familiar": memory.stored()}
    _, history = ex04.train_forward_model(memory.head(20, np.random.default_rng(0)), 40, sets, every=20)
    assert history["step"] == [0, 20, 40] and history[("familiar", "mse")][-1] < history[("familiar", "mse")][0]
    with pytest.raises(ValueError, match="ints >= 1"):
        ex04.train_forward_model(memory, 0, sets)
    with pytest.raises(ValueError, match="Unknown region 'north'"):
        ex04.collect("map1", 5, 0, region="north")
    end = {(size, s): {"familiar": 1.0, "map2": 2.0 * size, "unseen_map1": 1.0} for size in (1, 3) for s in (0, 1)}
    assert ex04.ratios_of(end) == {"map2": {1: [2.0, 2.0], 3: [6.0, 6.0]}, "unseen_map1": {1: [1.0, 1.0], 3: [1.0, 1.0]}}


def results_of(mine, others: dict) -> dict:
    """00's {policy: (rows, curves)} from explored m² per start."""
    def rows(values):
        return [{"explored_m2": float(v)} for v in values], None
    return {ex00.POLICY_LABEL: rows(mine), **{name: rows(v) for name, v in others.items()}}


def test_00_runs_enough_starts_for_a_verdict_and_names_no_winner_from_three():
    assert ex00.N_COMPARE >= MIN_PAIRED_SAMPLES
    lead = np.linspace(1.0, 3.0, 10)
    three = ex00.baseline_verdicts(results_of(lead[:3] + 10, {"reflex": np.full(3, 10.0)}))
    assert compare_module.verdict(three["reflex"]) == "too few to decide (n = 3 paired samples; 10 needed)"
    ten = ex00.baseline_verdicts(results_of(lead + 10, {"reflex": np.full(10, 10.0)}))
    assert compare_module.verdict(ten["reflex"]) == f"{ex00.POLICY_LABEL} explores more"
    with pytest.raises(ValueError, match="folder's path"):
        ex00.policy(True, "")
    with pytest.raises(ValueError, match="int >= 1"):
        notebook_runs.recorded_map2_test("x.pt", "x.rrd", 0, None)


def test_00_reference_verdicts_are_compare_verdicts_of_the_report():
    row = {"map": "m", "a": "curiosity", "b": "spin", "diff_m2": 0.4, "diff_ci_low": -0.4, "diff_ci_high": 1.2,
           "decided": False}
    report = {"comparisons": [row, {**row, "b": "random", "decided": True, "diff_ci_low": 0.1}]}
    assert ex00.reference_verdicts(report, others=("spin",)) == ["m: curiosity − spin: +0.4 m² [-0.4, +1.2] → not decided"]


def test_06_ex1_verdict_needs_ten_starts_and_its_check_does_not_reward_a_guess():
    lead = {"best.pt": np.linspace(20, 22, 10), "best_paper.pt": np.linspace(10, 12, 10), "last.pt": np.full(10, 15.0)}
    assert ex06.ex1_verdict(lead).endswith("best.pt explores more")
    few = {name: v[:3] for name, v in lead.items()}
    assert ex06.ex1_verdict(few).endswith("too few to decide (n = 3 paired samples; 10 needed)")
    assert ex.check_ex_06_1("best.pt", lead).passed and not ex.check_ex_06_1("last.pt", lead).passed


from explore_kit.course import ex05_training as ex05  # noqa: E402


def test_05_run_plan_is_memoised_and_refuses_a_bad_episode_count():
    assert ex05.run_plan(True) is ex05.run_plan(True)
    plan = ex05.run_plan(True)
    assert len(plan.seeds) == 2 and plan.cfg.episodes >= 1
    with pytest.raises(ValueError, match="train_episodes must be"):
        ex05.run_plan(False, True, 0)


def test_05_the_picks_and_the_last_mean():
    rows = [{"steps": 40, "coverage": 0.1}, {"steps": 90, "coverage": 0.2}, {"steps": 90, "coverage": 0.3},
            {"steps": 60, "coverage": 0.1}]
    assert ex05.paper_pick(rows) is rows[2]
    assert ex05.validation_pick(VALIDATION) is VALIDATION[1]
    assert ex05.last_mean(rows, "steps", 2) == 75.0
    with pytest.raises(ValueError, match="last must be"):
        ex05.last_mean(rows, "steps", 0)


def test_05_verdict_needs_ten_samples_and_then_names_the_winner():
    rng = np.random.default_rng(0)
    high, low = rng.normal(30.0, 1.0, 10), rng.normal(20.0, 1.0, 10)
    assert ex05.verdict(high[:2], low[:2], "a", "b", "explores more").startswith("too few to decide (n = 2")
    assert ex05.verdict(high, low, "a", "b", "explores more").startswith("a explores more (+")
    assert ex05.verdict(low, high, "a", "b", "explores more", paired=True).startswith("b explores more (-")
    assert ex05.verdict(high, high[::-1], "a", "b", "explores more", paired=True).startswith("not decided")


def test_06_helpers_read_a_report_and_refuse_what_is_not_there():
    c = {"map": "map2", "a": "curiosity", "b": "reflex", "diff_m2": -7.7, "diff_ci_low": -10.6, "diff_ci_high": -4.9,
         "decided": True, "paired_samples": 50}
    report = {"maps": [{"map": "map2"}, {"map": "real/depot"}], "rows": [{"map": "map2"}, {"map": "real/depot"}],
              "comparisons": [c, {**c, "b": "curiosity (paper pick)"}, {**c, "a": "curiosity (paper pick)", "b": "spin"},
                              {**c, "map": "real/depot"}]}
    assert ex06.comparison(report, "map2", "curiosity", "reflex") is c
    assert ex06.say(c) == "curiosity − reflex: -7.7 m² [-10.6, -4.9] → reflex explores more"
    assert ex06.say({**c, "paired_samples": 3}).endswith("too few to decide (n = 3 paired samples; 10 needed)")
    kept = ex06.one_map(report, "map2", ex06.key_pair)
    assert [(k["a"], k["b"]) for k in kept["comparisons"]] == [("curiosity", "reflex"), ("curiosity", "curiosity (paper pick)")]
    assert kept["maps"] == [{"map": "map2"}] and kept["rows"] == [{"map": "map2"}]
    with pytest.raises(ValueError, match="no comparison of 'curiosity' against 'wall'"):
        ex06.comparison(report, "map2", "curiosity", "wall")
    with pytest.raises(ValueError, match="train_episodes must be"):
        notebook_runs.test_runs(True, False, 0)
    with pytest.raises(ValueError, match="at least two weights files"):
        ex06.ex1_verdict({"best.pt": np.ones(10)})
