"""Training the learned explorer: PPO on many twin robots, each on a generated map.

The loop, one rollout at a time (`ExplorerTrainer.rollout`, then `.learn`):

1. every `maps_every` rollouts: a new TwinWorld of `n_envs` robots, each on a map drawn from
   the training pool (`generate(seed)` of TRAIN_SEEDS only) at a random free start;
2. `rollout_steps` steps of every robot: observation (`map_view.ExplorerView`), an action
   sampled from pi(. | o), the reward

       r_t = (explored m² after the step) - (explored m² before it)   (the env's coverage)
             - collision_penalty                                      on a collision, which ends
                                                                      the episode

   and an episode also ends after EnvConfig.max_steps (400) steps, bootstrapped;
3. GAE and PPO's clipped update (`explorer_ppo`).

Every `validate_every` rollouts the greedy policy runs once from the start of each
validation map (generated from VALIDATION_SEEDS: never Map-2, the real maps or the held-out
test maps) for 400 steps in the twin; the best mean explored area so far is saved as
best.pt. Logs: train.csv (one row a rollout) and validation.csv in the run folder. A
checkpoint at every new set of maps lets `--resume` continue exactly where a killed run was.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm.auto import tqdm

from explore_kit.config import EnvConfig
from explore_kit.learn.explorer_net import ExplorerNet, save_explorer
from explore_kit.learn.explorer_ppo import PPOSettings, advantages, ppo_update
from explore_kit.learn.checkpoints import read_checkpoint
from explore_kit.learn.runtime import set_torch_for_small_nets
from explore_kit.world.generate import TRAIN_SEEDS, VALIDATION_SEEDS, generate
from explore_kit.world.map_view import ExplorerView, ExplorerViews, ViewSpec
from explore_kit.world.twin.world import TwinWorld

TRAIN_COLUMNS = ("rollout", "env_steps", "episodes", "explored_m2", "collision_rate",
                 "policy_loss", "value_loss", "entropy", "approx_kl", "elapsed_s", "steps_per_s")
VALIDATION_COLUMNS = ("rollout", "env_steps", "explored_m2", "collisions", "best")


@dataclass(frozen=True)
class ExplorerTrainConfig:
    """One training run of the explorer."""

    total_steps: int = 5_000_000
    """Env steps, summed over all robots."""
    n_envs: int = 64
    """Robots stepped together, one generated map each."""
    rollout_steps: int = 128
    """Steps of every robot between two PPO updates."""
    maps_every: int = 8
    """Rollouts on one set of maps (then new maps, new episodes)."""
    train_maps: int = 400
    """Training pool: generated maps of the first seeds of TRAIN_SEEDS that are valid."""
    validation_maps: int = 16
    """Validation maps: the first valid seeds of VALIDATION_SEEDS."""
    validate_every: int = 20
    """Rollouts between validations."""
    collision_penalty_m2: float = 0.5
    """Reward lost on a collision [m² of exploring], beside the episode's end. With 10 (and the
    entropy bonus at 0.01) PPO settled on spinning within 250 k steps: 16.6 m², no collision."""
    hidden: tuple[int, ...] = (128, 128)
    seed: int = 0
    ppo: PPOSettings = field(default_factory=lambda: PPOSettings(entropy_coef=0.03))
    view: ViewSpec = field(default_factory=ViewSpec)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["view"] = self.view.to_dict()
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ExplorerTrainConfig":
        d = dict(d)
        d["ppo"] = PPOSettings(**d["ppo"])
        d["view"] = ViewSpec.from_dict(d["view"])
        d["hidden"] = tuple(d["hidden"])
        return cls(**d)

    @property
    def rollouts(self) -> int:
        return math.ceil(self.total_steps / (self.n_envs * self.rollout_steps))


def step_reward(seen_before: np.ndarray, seen_after: np.ndarray, collided: np.ndarray,
                cell_m2: float, collision_penalty_m2: float) -> np.ndarray:
    """The explorer's reward of one step for every robot [m²]: the area it saw for the first
    time, (seen_after - seen_before) cells of cell_m2 [m²] each, less collision_penalty_m2
    where it collided (the episode ends there)."""
    gained = (np.asarray(seen_after) - np.asarray(seen_before)) * cell_m2
    return gained - np.where(np.asarray(collided), collision_penalty_m2, 0.0)


def valid_maps(seeds, count: int) -> list:
    """The first `count` generated maps of `seeds` (a seed that gives no valid map is skipped)."""
    maps = []
    for seed in seeds:
        if len(maps) == count:
            break
        try:
            maps.append(generate(seed))
        except ValueError:
            continue
    return maps


class ExplorerTrainer:
    """One run: its maps, robots, network, optimiser and logs; `run()` trains to the end."""

    def __init__(self, config: ExplorerTrainConfig, out_dir, env_config: EnvConfig | None = None,
                 resume: bool = False):
        self.config, self.out = config, Path(out_dir)
        self.env = env_config if env_config is not None else EnvConfig()
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        self.gen = torch.Generator().manual_seed(config.seed)
        self.pool = valid_maps(TRAIN_SEEDS, config.train_maps)
        self.validation = valid_maps(VALIDATION_SEEDS, config.validation_maps)
        self._clear = [np.nonzero(m.clear_cells(self.env.start_clearance_m)) for m in self.pool]
        self.net = ExplorerNet(config.view.size, config.hidden, self.gen)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=config.ppo.lr, eps=1e-5)
        self.views = ExplorerViews(config.n_envs, self.env, config.view)
        self.done_rollouts, self.env_steps, self.best = 0, 0, -math.inf
        self.elapsed_s = 0.0
        self.out.mkdir(parents=True, exist_ok=True)
        if resume and (self.out / "checkpoint.pt").is_file():
            self._load_checkpoint()
        else:
            self._start_logs()
        (self.out / "config.json").write_text(json.dumps(
            {"reward": "explorer", "kind": "explorer", "train": config.to_dict()}, indent=2) + "\n")

    # --- maps and episodes -------------------------------------------------------------------

    def new_maps(self) -> None:
        """A new world: every robot on a map drawn from the pool, at a random free start."""
        n = self.config.n_envs
        self.map_index = self.rng.integers(len(self.pool), size=n)
        self.world = TwinWorld([self.pool[i] for i in self.map_index], self.env, n)
        self.cell_m2 = self.pool[0].resolution_m ** 2
        self.steps = np.zeros(n, dtype=np.int64)
        self.obs = np.empty((n, self.config.view.size), dtype=np.float32)
        self._restart(np.arange(n))

    def _start_pose(self, robot: int) -> tuple[float, float, float]:
        m = int(self.map_index[robot])
        rows, cols = self._clear[m]
        i = int(self.rng.integers(len(rows)))
        x, y = self.pool[m].cell_to_world(rows[i], cols[i])
        return float(x), float(y), float(self.rng.uniform(-math.pi, math.pi))

    def _restart(self, robots: np.ndarray) -> None:
        """New episodes for `robots`: random free starts, empty maps, their first observations."""
        poses = np.array([self._start_pose(int(r)) for r in robots])
        self.world.reset(poses, robots=robots)
        self.steps[robots] = 0
        self.views.reset(robots, poses, [self.pool[self.map_index[r]] for r in robots])
        self.obs[robots] = self.views.observe(self.world.ranges, self.world.states[:, :3],
                                              robots=robots)

    # --- one rollout -------------------------------------------------------------------------

    @torch.inference_mode()
    def rollout(self) -> dict:
        """rollout_steps steps of every robot; returns the batch and the episodes that ended."""
        cfg, n, t_max = self.config, self.config.n_envs, self.config.rollout_steps
        obs = np.empty((t_max, n, cfg.view.size), dtype=np.float32)
        actions = np.empty((t_max, n), dtype=np.int64)
        log_probs = np.empty((t_max, n), dtype=np.float32)
        values = np.empty((t_max, n), dtype=np.float32)
        rewards = np.empty((t_max, n), dtype=np.float32)
        dones = np.zeros((t_max, n), dtype=np.float32)
        ended = []
        for t in range(t_max):
            obs[t] = self.obs
            logits, value = self.net(torch.from_numpy(self.obs))
            action = torch.multinomial(torch.softmax(logits, -1), 1, generator=self.gen).squeeze(1)
            actions[t] = action.numpy()
            log_probs[t] = torch.log_softmax(logits, -1).gather(1, action[:, None]).squeeze(1).numpy()
            values[t] = value.numpy()
            before = self.world.n_seen.copy()
            self.world.step(actions[t])
            self.steps += 1
            collided = self.world.collided.copy()
            rewards[t] = step_reward(before, self.world.n_seen, collided, self.cell_m2,
                                     cfg.collision_penalty_m2)
            self.obs = self.views.observe(self.world.ranges, self.world.states[:, :3], actions[t])
            out_of_time = ~collided & (self.steps >= self.env.max_steps)
            if out_of_time.any():  # bootstrap the value of the state the episode stopped in
                _, last = self.net(torch.from_numpy(self.obs[out_of_time]))
                rewards[t][out_of_time] += cfg.ppo.gamma * last.numpy()
            finished = np.flatnonzero(collided | out_of_time)
            if finished.size:
                dones[t, finished] = 1.0
                for r in finished:
                    ended.append((float(self.world.n_seen[r] * self.cell_m2), bool(collided[r])))
                self._restart(finished)
        _, last_values = self.net(torch.from_numpy(self.obs))
        self.env_steps += t_max * n
        return {"obs": obs, "actions": actions, "log_probs": log_probs, "values": values,
                "rewards": rewards, "dones": dones, "last_values": last_values.numpy(),
                "ended": ended}

    def learn(self, batch: dict) -> dict:
        """GAE and the PPO update on one rollout's batch; returns the update's statistics."""
        ppo = self.config.ppo
        adv, returns = advantages(batch["rewards"], batch["values"], batch["dones"],
                                  batch["last_values"], ppo.gamma, ppo.gae_lambda)
        flat = lambda a: torch.from_numpy(np.ascontiguousarray(a.reshape(-1, *a.shape[2:])))
        return ppo_update(self.net, self.optimizer, flat(batch["obs"]), flat(batch["actions"]),
                          flat(batch["log_probs"]), flat(adv), flat(returns), ppo, self.gen)

    # --- validation ----------------------------------------------------------------------------

    @torch.inference_mode()
    def validate(self) -> tuple[float, int]:
        """(mean explored m², collisions) of the greedy policy from each validation map's start,
        max_steps steps, in the twin; an episode stops at its collision."""
        maps = self.validation
        world = TwinWorld(maps, self.env, len(maps))
        world.reset(np.array([m.start for m in maps]))
        views = [ExplorerView(self.env, self.config.view) for _ in maps]
        obs = np.stack([v.observe(world.ranges[i], world.states[i, :3]) for i, v in enumerate(views)])
        alive = np.ones(len(maps), dtype=bool)
        explored = np.zeros(len(maps))
        for _ in range(self.env.max_steps):
            logits, _ = self.net(torch.from_numpy(obs))
            action = logits.argmax(1).numpy()
            world.step(action)
            explored[alive] = world.n_seen[alive] * maps[0].resolution_m ** 2
            alive &= ~world.collided
            if not alive.any():
                break
            for i in np.flatnonzero(alive):
                obs[i] = views[i].observe(world.ranges[i], world.states[i, :3], int(action[i]))
        return float(explored.mean()), int((~alive).sum())

    # --- the whole run -------------------------------------------------------------------------

    def run(self, progress: bool = True, on_rollout=None) -> Path:
        """Train to config.total_steps; returns the run folder (best.pt, last.pt, logs).
        on_rollout(row): called with every train.csv row (a dict), and with every
        validation.csv row (it has "best"), e.g. to draw the curves live in Rerun."""
        cfg = self.config
        bar = tqdm(total=cfg.rollouts, initial=self.done_rollouts, desc="explorer rollouts",
                   disable=not progress)
        started = time.perf_counter() - self.elapsed_s
        while self.done_rollouts < cfg.rollouts:
            if self.done_rollouts % cfg.maps_every == 0:
                self.elapsed_s = time.perf_counter() - started
                self._save_checkpoint()
                self.new_maps()
            batch = self.rollout()
            stats = self.learn(batch)
            self.done_rollouts += 1
            elapsed = time.perf_counter() - started
            ended = batch["ended"]
            row = {"rollout": self.done_rollouts, "env_steps": self.env_steps, "episodes": len(ended),
                   "explored_m2": float(np.mean([e[0] for e in ended])) if ended else float("nan"),
                   "collision_rate": float(np.mean([e[1] for e in ended])) if ended else float("nan"),
                   **stats, "elapsed_s": elapsed, "steps_per_s": self.env_steps / max(elapsed, 1e-9)}
            self._log("train.csv", TRAIN_COLUMNS, row)
            if on_rollout is not None:
                on_rollout(row)
            if self.done_rollouts % cfg.validate_every == 0 or self.done_rollouts == cfg.rollouts:
                mean, collisions = self.validate()
                better = mean > self.best
                if better:
                    self.best = mean
                    self._save_policy("best.pt")
                row = {"rollout": self.done_rollouts, "env_steps": self.env_steps,
                       "explored_m2": mean, "collisions": collisions, "best": int(better)}
                self._log("validation.csv", VALIDATION_COLUMNS, row)
                if on_rollout is not None:
                    on_rollout(row)
            bar.update(1)
        bar.close()
        self.elapsed_s = time.perf_counter() - started
        self._save_policy("last.pt")
        self._save_checkpoint()
        return self.out

    # --- files ---------------------------------------------------------------------------------

    def _save_policy(self, name: str) -> None:
        save_explorer(self.out / name, self.net, self.config.view, self.env.n_beams,
                      {"env_steps": self.env_steps, "rollout": self.done_rollouts,
                       "seed": self.config.seed, "validation_m2": self.best})

    def _start_logs(self) -> None:
        for name, columns in (("train.csv", TRAIN_COLUMNS), ("validation.csv", VALIDATION_COLUMNS)):
            with open(self.out / name, "w", newline="") as f:
                csv.writer(f).writerow(columns)

    def _log(self, name: str, columns, row: dict) -> None:
        with open(self.out / name, "a", newline="") as f:
            csv.writer(f).writerow([f"{row[c]:.6g}" if isinstance(row[c], float) else row[c]
                                    for c in columns])

    def _rows(self, name: str) -> int:
        with open(self.out / name, newline="") as f:
            return sum(1 for _ in f) - 1

    def _save_checkpoint(self) -> None:
        state = {"net": self.net.state_dict(), "optimizer": self.optimizer.state_dict(),
                 "rng": json.dumps(self.rng.bit_generator.state), "torch_rng": self.gen.get_state(),
                 "done_rollouts": self.done_rollouts, "env_steps": self.env_steps,
                 "best": self.best, "elapsed_s": self.elapsed_s,
                 "rows": {n: self._rows(n) for n in ("train.csv", "validation.csv")},
                 "config": json.dumps(self.config.to_dict())}
        tmp = self.out / "checkpoint.pt.tmp"
        torch.save(state, tmp)
        tmp.replace(self.out / "checkpoint.pt")

    def _load_checkpoint(self) -> None:
        state = read_checkpoint(self.out / "checkpoint.pt")
        if json.loads(state["config"]) != json.loads(json.dumps(self.config.to_dict())):
            raise ValueError(f"The checkpoint in {self.out} was made with other settings; resume "
                             f"with the same ones or use a new folder.")
        self.net.load_state_dict(state["net"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.rng.bit_generator.state = json.loads(state["rng"])
        self.gen.set_state(state["torch_rng"])
        self.done_rollouts, self.env_steps = state["done_rollouts"], state["env_steps"]
        self.best, self.elapsed_s = state["best"], state["elapsed_s"]
        for name, rows in state["rows"].items():  # drop rows logged after the checkpoint
            lines = (self.out / name).read_text().splitlines(keepends=True)[:rows + 1]
            (self.out / name).write_text("".join(lines))


def train_explorer(config: ExplorerTrainConfig, out_dir, env_config: EnvConfig | None = None,
                   resume: bool = False, progress: bool = True) -> Path:
    """Train one explorer run into `out_dir` (see the module text); returns the folder."""
    set_torch_for_small_nets()
    return ExplorerTrainer(config, out_dir, env_config, resume).run(progress)
