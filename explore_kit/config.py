"""Every number of the kit in one place: frozen dataclasses with units.

`paper()` is Table I of the paper; `quick()` is a small version for tests and notebooks.
Fields the paper does not give are marked "(not in the paper)" and discussed in docs/results.md,
section "Choices and departures from the paper".
"""

from __future__ import annotations

import dataclasses
import importlib
import math
import os
import sys
import warnings
from dataclasses import asdict, dataclass, field, replace


@dataclass(frozen=True)
class EnvConfig:
    """The simulated robot, its LiDAR and the episode rules (Sec. III-A to III-D)."""

    n_beams: int = 200
    """LiDAR beams per scan; the state S_t is their ranges (Sec. III-B)."""
    fov_rad: float = math.pi
    """LiDAR field of view [rad], centred on the heading (not in the paper: a 180 deg SICK LMS
    as on a Pioneer P3-DX)."""
    max_range_m: float = 5.0
    """LiDAR maximum range [m]; a beam that hits nothing reads this (not in the paper)."""
    lidar_height_m: float = 0.30
    """Height of the LiDAR above the floor [m]: above the robot's body, so beams never hit it."""
    wheel_speed_rad_s: float = 5.0
    """The one non-zero wheel speed of Sec. III-C [rad/s]; with the 0.0975 m wheel this is
    0.49 m/s forward (not in the paper)."""
    control_period_s: float = 0.1
    """Time one action is held: one env step [s] (not in the paper)."""
    physics_hz: int = 60
    """Physics steps per second [Hz]; control_period_s * physics_hz substeps per env step."""
    max_steps: int = 400
    """Episode length limit [steps] (Table I: maximum steps per episode)."""
    collision_reward: float = -100.0
    """Extrinsic reward on collision (Eq. 8); every other step gives 0."""
    wall_height_m: float = 0.5
    """Height of the walls built from the occupancy grid [m]."""
    robot_urdf: str = "diffbot.urdf"
    """Robot model in explore_kit/assets/: a 0.45 x 0.38 m body, two 0.0975 m wheels 0.33 m
    apart and a rear caster, the size of a Pioneer P3-DX (not in the paper)."""
    start_clearance_m: float = 0.45
    """Free distance kept around a random start pose [m] (used when a map gives no start)."""
    random_start: bool = False
    """Start each episode at a random free pose instead of the map's `start`."""
    sim: str = field(default_factory=lambda: default_sim())
    """The world the robot runs in (not in the paper): "pybullet" (explore_kit.world.sim, the
    kit's physics: the walls as a mesh, the robot's URDF, contacts) or "twin"
    (explore_kit.world.twin: the numba twin, the motion fitted to pybullet's, the LiDAR
    marched on the grid, the body box against the wall cells; much faster per step). The
    default is "pybullet" where pybullet imports, else "twin", said once per process
    (`default_sim`); an explicit "pybullet" where it is missing is refused when an env is
    made. What a run's config says is what it ran in."""

    def __post_init__(self):
        check_choice(self.sim, SIMS, "sim")

    @property
    def substeps(self) -> int:
        """Physics substeps per env step."""
        return max(1, round(self.control_period_s * self.physics_hz))


@dataclass(frozen=True)
class AgentConfig:
    """Double DQN (Sec. II-E, III-F, Table I)."""

    hidden_sizes: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the Q-network 200-64-64-3 (Sec. III-F)."""
    gamma: float = 0.99
    """Discount factor gamma of Eq. 1 (Table I)."""
    learning_rate: float = 0.002
    """Adam learning rate alpha (Table I)."""
    buffer_size: int = 20_000
    """Experience replay memory capacity [transitions] (Table I)."""
    batch_size: int = 64
    """Transitions per gradient step (Table I)."""
    target_sync_episodes: int = 7
    """Copy the online weights into the target network every this many episodes (Table I)."""
    loss: str = "huber"
    """TD loss: "huber" (smooth L1, as DQN's error clipping) or "mse" (not in the paper)."""
    epsilon_start: float = 1.0
    """Exploration rate of the first episode (not in the paper)."""
    epsilon_end: float = 0.05
    """Exploration rate after the decay (not in the paper)."""
    epsilon_decay_episodes: int = 300
    """Episodes over which epsilon falls linearly from start to end (not in the paper); used
    when epsilon_decay_steps is None, epsilon then fixed for a whole episode."""
    epsilon_decay_steps: int | None = None
    """Env steps over which epsilon falls linearly from start to end, counted over the whole
    run and set anew before every action [env steps] (not in the paper); None: decay over
    epsilon_decay_episodes episodes instead. A run with a step budget (TrainConfig.total_steps)
    should use it, so every run explores on the same schedule however long its episodes."""
    backend: str = "fast"
    """How the networks are trained (not in the paper): "torch" (nn.Sequential, autograd,
    torch.optim.Adam: the code to read) or "fast" (explore_kit.learn.fast.flat_nets: flat weights, a
    hand-written backward pass, faster per update). Same initial weights and the same numbers
    up to float32 rounding (explore_kit.learn.fast.flat_nets); "fast" trained the reference run in results/."""
    target: str = "double"
    """The TD target of every update: "double" (Double DQN, Eq. 7, the paper's) or "dqn"
    (DQN, Eq. 6: the target net both picks and values the next action; for comparison,
    notebook 03). Both backends use it (DDQNAgent.td_target)."""

    def __post_init__(self):
        check_count(self.epsilon_decay_steps, "AgentConfig.epsilon_decay_steps", minimum=0)


@dataclass(frozen=True)
class CuriosityConfig:
    """The forward model of the Intrinsic Curiosity Module (Sec. III-E, Fig. 4, Eq. 9)."""

    hidden_sizes: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the forward model 201-64-64-200 (Sec. III-F)."""
    learning_rate: float = 0.002
    """Adam learning rate of the forward model (Sec. IV-A)."""
    scale: float = 10.0
    """Weight of the intrinsic reward in the total reward: r = r_ext + scale * r_int
    (not in the paper). Chosen on Map-1 only: of 10, 100 and 1000, 10 explored the most in
    the last 100 of 300 training episodes, mean over seeds 0-2 (docs/results.md, "Curiosity scale")."""
    error: str = "mse"
    """Eq. 9's error: "mse" (mean squared error, as Pathak et al.) or "signed" (Eq. 9 as
    printed: the mean of signed differences, which cancel)."""
    # --- beyond the paper (issue 9, the curiosity study); the defaults are the paper's form ---
    module: str = "forward"
    """Which curiosity pays the intrinsic reward (not in the paper): "forward" (the paper's
    forward model on the scan, explore_kit.learn.curiosity), "rnd" (random network distillation,
    Burda et al. 2019, explore_kit.learn.rnd) or "icm" (the whole Intrinsic Curiosity Module of
    Pathak et al. 2017 with its inverse model and learned features, explore_kit.learn.icm)."""
    normalize: str = "none"
    """How the intrinsic reward is normalised before scaling (not in the paper): "none" (the
    paper: r_int as the module measures it), "std" (divided by a running standard deviation
    of the discounted intrinsic return, as Burda et al. 2019) or "centred" (its running mean
    subtracted first, so a familiar transition pays less than zero and the reward stops
    being a survival bonus). explore_kit.learn.rewards.IntrinsicNormalizer."""
    relabel: bool = False
    """False (the paper, as the kit always did): the stored reward r_ext + scale * r_int is
    computed once, when the transition is collected, and never refreshed. True: the replay
    memory stores the rest of the reward and the intrinsic part is recomputed by the current
    module for every sampled batch (not in the paper)."""
    feature_size: int = 64
    """Output width of RND's target and predictor and of ICM's learned features (not in the
    paper; Pathak et al. 2017 use 288 features of 42 x 42 images)."""
    icm_beta: float = 0.2
    """ICM's weight of the forward loss against the inverse loss, (1 - beta) L_I + beta L_F:
    beta = 0.2 of Pathak et al. 2017 (Sec. 2.2, Eq. 7; Sec. 3)."""
    coverage_scale: float = 1.0
    """Weight of the coverage reward, the explored m² gained by a step, for the rewards
    "coverage" and "curiosity+coverage" (not in the paper; Chaplot et al. 2020 pay the
    gained area)."""


@dataclass(frozen=True)
class TrainConfig:
    """The training protocol (Sec. IV-A) and everything it holds."""

    episodes: int = 1000
    """Training episodes on Map-1 (Table I); with a step budget (total_steps), the most
    episodes a run may play."""
    total_steps: int | None = None
    """The run's training budget [env steps], the same for every run that sets it: training
    stops once the run has taken this many env steps, the episode that reaches it cut there
    (truncated, as at max_steps: not a collision), so a run ends with exactly total_steps
    env steps unless it plays `episodes` episodes first (not in the paper). None: train
    config.episodes episodes, however many steps they take (the paper's protocol)."""
    eval_episodes: int = 50
    """Test episodes of each policy on each test map: one from each of the first this many
    poses of the map's fixed start set, maps/NAME.starts.csv (not in the paper)."""
    selection: str = "validation"
    """Which weights become best.pt: "validation" (the greedy policy with the most explored
    area on the map's validation starts, checked every `validation_every` episodes; the
    paper's pick is kept too, as best_paper.pt) or "paper" (the training episode with the
    most steps, as Sec. IV-B; not in the paper: the paper's pick is a lucky epsilon-greedy
    episode, whose weights run greedily explore far less)."""
    validation_every: int = 25
    """Episodes between two validation checks (selection "validation")."""
    validation_starts: int = 10
    """Validation episodes per check: the first this many poses of the training map's
    validation start set (maps/map1.validation.csv)."""
    random_start: bool = True
    """Start every training and test episode at a random free pose drawn from the run's seed,
    not at the map's `start` (not in the paper: with one start, deterministic physics and a
    greedy policy, every test episode would be the same episode)."""
    memory: int = 1
    """Observation memory [scans]: the Q-network sees the last `memory` scans stacked, oldest
    first, memory x n_beams inputs (the first scan of an episode repeated to fill the stack).
    1 is the paper's single scan; more is not in the paper (explore_kit.world.stacking)."""
    env: EnvConfig = field(default_factory=EnvConfig)
    agent: AgentConfig = field(default_factory=AgentConfig)
    curiosity: CuriosityConfig = field(default_factory=CuriosityConfig)

    def __post_init__(self):
        check_count(self.total_steps, "TrainConfig.total_steps", minimum=1)

    def to_dict(self) -> dict:
        """All fields as plain Python values (for manifests and recording properties)."""
        return asdict(self)


def from_dict(values: dict) -> TrainConfig:
    """A TrainConfig from its `to_dict()` form, as config.json and manifest.json store it
    (lists become tuples again). ValueError naming the field if one is unknown."""
    def fields(cls, sub: dict) -> dict:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(sub) - known
        if unknown:
            raise ValueError(f"Unknown {cls.__name__} field {sorted(unknown)[0]!r} in a stored config.")
        return {k: tuple(v) if isinstance(v, list) else v for k, v in sub.items()}

    nested = {"env": EnvConfig, "agent": AgentConfig, "curiosity": CuriosityConfig}
    top = fields(TrainConfig, {k: v for k, v in values.items() if k not in nested})
    return TrainConfig(**top, **{k: cls(**fields(cls, values.get(k, {}))) for k, cls in nested.items()})


def paper() -> TrainConfig:
    """Table I of the paper: 1,000 episodes of at most 400 steps."""
    return TrainConfig()


def quick() -> TrainConfig:
    """A few minutes' worth of the same protocol, for tests and notebooks in quick mode."""
    return TrainConfig(
        episodes=30,
        eval_episodes=3,
        validation_every=10,
        validation_starts=3,
        env=EnvConfig(max_steps=150),
        agent=AgentConfig(epsilon_decay_episodes=20),
    )


def with_changes(config, **changes):
    """A copy of a frozen config with some fields changed (dataclasses.replace)."""
    return replace(config, **changes)


def check_choice(value, allowed, what: str):
    """`value` if it is one of `allowed`, else ValueError in one sentence:
    "Unknown reward 'novelty': use 'extrinsic' or 'curiosity'."."""
    if value not in allowed:
        names = [repr(choice) for choice in allowed]
        options = names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"
        raise ValueError(f"Unknown {what} {value!r}: use {options}.")
    return value


def check_count(value, what: str, minimum: int):
    """`value` if it is None or a whole number >= `minimum`, else ValueError in one sentence
    naming the field `what`."""
    whole = isinstance(value, int) and not isinstance(value, bool)
    if value is not None and (not whole or value < minimum):
        raise ValueError(f"{what} must be None or a whole number of env steps of at least "
                         f"{minimum}, got {value!r}.")
    return value


QUICK_ENV_VAR = "EXPLORE_KIT_QUICK"


def quick_mode() -> bool:
    """True when the environment variable EXPLORE_KIT_QUICK is 1 (tests, labs in a hurry)."""
    return os.environ.get(QUICK_ENV_VAR, "0").strip().lower() in ("1", "true", "yes")


def from_environment() -> TrainConfig:
    """`quick()` if EXPLORE_KIT_QUICK=1 is set, else `paper()`: what notebooks use. Its world
    is `default_sim()`: pybullet where it imports, else the twin (said once)."""
    config = quick() if quick_mode() else paper()
    sim = default_sim()
    return config if sim == config.env.sim else replace(config, env=replace(config.env, sim=sim))


SIMS = ("pybullet", "twin")
"""The worlds a robot can run in (EnvConfig.sim)."""

TWIN_FALLBACK = ("pybullet is not installed on this platform: the kit runs on the twin world "
                 "(sim='twin')")
"""What the kit says, once per process, when it runs on the twin because pybullet is missing."""

_fallback_said = False


def pybullet_imports() -> bool:
    """True if pybullet can be imported in this process."""
    try:
        importlib.import_module("pybullet")
    except ImportError:
        return False
    return True


def _caller_level() -> int:
    """The warnings stacklevel of the first caller outside this module and the dataclass
    code it generates (EnvConfig's __init__), so the warning names the user's line."""
    level, frame = 2, sys._getframe(2)
    while frame is not None and (frame.f_code.co_filename == __file__ or (
            frame.f_code.co_filename == "<string>" and frame.f_code.co_name == "__init__")):
        level, frame = level + 1, frame.f_back
    return level


def default_sim() -> str:
    """The world of a default config: 'pybullet' where pybullet imports, else 'twin', with a
    RuntimeWarning (TWIN_FALLBACK) the first time in this process."""
    global _fallback_said
    if pybullet_imports():
        return "pybullet"
    if not _fallback_said:
        _fallback_said = True
        warnings.warn(TWIN_FALLBACK, RuntimeWarning, stacklevel=_caller_level())
    return "twin"


def default_jobs() -> int:
    """Parallel processes: one per core this process may run on."""
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)
