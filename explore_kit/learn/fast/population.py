"""Population training: K training runs in one process, stepped in lock step, their networks
updated together by batched matrix products.

Each run is a `run.Run`, started, ended episode by episode and finished by the same methods
`train` calls, so it keeps everything `train` gives it: its env, RNGs, replay memory, epsilon,
step budget, target sync, log, validation, checkpoints and policies, in a run folder written
exactly as `train` writes it (so `train(..., resume=True)` resumes a member's folder, and a
population resumes folders that `train` started). What the runs share is the arithmetic: every
tick each run takes one env step, and then one `fastnets.StackedMLP` op per layer computes the
forward and backward passes of all K Q-networks (and of all the paper's forward models), one
`fastnets.StackedAdam` step updates them all. The study's other options (issue 9) ride along:
a normalised or coverage reward is each run's own arithmetic on its own numbers
(`learner.Learner.stored_reward`), and an RND or ICM module, which has no stacked form, computes
its reward and takes its update alone, per run, while its Q-networks still batch with the rest.

Same numbers, bit for bit: a run trained in a population writes the same log (all columns
but wall_s), validation.csv, policies and checkpoints as the same run trained alone
(tests/test_population.py, one torch thread with denormals flushed, as train() sets). Every
batched op gives, row by row, the bits of the op the single run calls: torch.baddbmm those
of addmm (and of addmv for the forward model's single input), bmm those of mm, a sum over
dim 1 that over dim 0, the Adam ops on a stack those on a row, each loss a mean per row.
That is what this CPU's torch build does, not a promise of torch's; the test checks it on
every machine. Acting stays per run: a batched 64 -> 3 layer on one input does not give
addmv's bits (measured; torch takes another kernel for so small a product), and
it costs little.

    rows = train_population(quick(), runs=[("curiosity", 0, "out/c0"), ("extrinsic", 1, "out/e1")])

`population_speed.measure_population_speed` times a population against a single run (env steps
per second) and splits a tick's time into its parts.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from tqdm.auto import tqdm

from explore_kit.config import TrainConfig, paper
from explore_kit.learn.agent import fast_q_update, td_target
from explore_kit.learn.curiosity import (fast_forward_model_update, forward_model_input,
                                         prediction_error)
from explore_kit.learn.episode import EpisodeSums
from explore_kit.learn.fast import flat_nets as fastnets
from explore_kit.learn.fast.population_checks import (PopulationRun, check_population,
                                                      stacks_curiosity)
from explore_kit.learn.replay import Batch
from explore_kit.learn.run import Run, run_context
from explore_kit.learn.runtime import set_torch_for_small_nets
from explore_kit.store.run_folder import RunFolder


# --- one member ---------------------------------------------------------------------------------


class Member:
    """One run of a population: a `run.Run`, started, ended and finished exactly as `train`
    does it, stepped one env step per tick with the parts of its `Learner`."""

    def __init__(self, spec: PopulationRun, map_name, overwrite: bool, resume: bool):
        self.spec, self.config = spec, spec.config
        self.run = Run.start(spec.config, map_name, spec.reward, spec.seed, spec.out_dir,
                             overwrite=overwrite, resume=resume)
        # Run() seeds torch's global RNG and checkpoints store it: keep this run's state.
        self.torch_rng = torch.get_rng_state()
        self.history: list[dict] = []
        self.obs = None  # the current scan; None: the next tick starts an episode
        self.sums: EpisodeSums | None = None
        self.epsilon = math.nan  # of the episode's first action, as its log row says
        self.step = 0  # steps taken in the current episode [env steps]

    @property
    def episode(self) -> int:
        """The episode the run is in (or starts next)."""
        return self.run.episode

    @property
    def done(self) -> bool:
        """True once the run has trained all its episodes or spent its step budget."""
        return self.run.done

    def begin_episode(self) -> None:
        """Reset the env as run_episode does (the run's seed in episode 0 only)."""
        self.sums = EpisodeSums(self.run.episode)
        self.obs, _ = self.run.env.reset(seed=self.run.reset_seed)
        self.epsilon = self.run.epsilon
        self.step = 0

    def act(self) -> int:
        """Epsilon-greedy, per run: rng.random(), then rng.integers or the greedy action;
        epsilon the episode's, or that of this env step (`Run.epsilon_at`, as train's)."""
        epsilon = self.run.epsilon_at(self.step)
        self.step += 1
        return self.run.agent.act(self.obs, epsilon, self.run.rng)

    def store(self, action: int, reward: float, next_obs, terminated: bool, r_int: float) -> None:
        """The transition into the replay memory with the reward the run's Learner stores
        (`Learner.store`), and into the episode's sums."""
        self.run.learner.store(self.obs, action, reward, next_obs, terminated, r_int)
        self.sums.add_step(reward, r_int)

    @property
    def ready(self) -> bool:
        """True once the replay memory holds a batch: from then on every step learns."""
        return self.run.learner.ready

    def learn_alone(self) -> None:
        """`Learner.learn` on this run's nets alone (used while the stack cannot be)."""
        self.sums.add_losses(*self.run.learner.learn())

    def end_step(self, next_obs, terminated: bool, truncated: bool, info: dict) -> dict | None:
        """Move on to `next_obs`; at an episode's end do what train() does after one
        (`Run.end_episode`, with this member's torch RNG state in place, as its checkpoint
        stores it) and return the log row. An episode that spends the run's step budget ends
        there, truncated (`Run.budget_reached`), as `run_episode(max_steps=...)` ends it."""
        self.obs = next_obs
        if not (terminated or truncated or self.run.budget_reached(info["step"])):
            return None
        row = self.sums.row(info)
        row["epsilon"] = self.epsilon
        torch.set_rng_state(self.torch_rng)
        self.run.end_episode(row)
        self.history.append(row)
        self.obs = None
        if self.done:
            self.run.finish()
        return row

    def close(self) -> None:
        self.run.close()


# --- the population -----------------------------------------------------------------------------


def _sample_into(buffer, batch_size: int, arrays: dict, row: int) -> None:
    """ReplayBuffer.sample's draw (`ReplayBuffer.draw`) copied into row `row` of the stacked
    batch arrays instead of new ones."""
    index = buffer.draw(batch_size)
    for name, stacked in arrays.items():
        np.take(getattr(buffer, name), index, axis=0, out=stacked[row])


class Population:
    """K members stepped in lock step. Their Q-networks (online and target) and, for the
    curiosity members, forward models are rows of `fastnets.StackedMLP`s; `tick` takes one env
    step of every member and then one batched update of all of them."""

    def __init__(self, members: list[Member]):
        self.members = list(members)
        self._stack()

    def _stack(self) -> None:
        """(Re)build the stacks for the members now in the population."""
        members = self.members
        if not members:
            return
        agents = [m.run.agent for m in members]
        self.q = fastnets.StackedMLP([a.online.layers for a in agents])
        self.q_target = fastnets.StackedMLP([a.target.layers for a in agents])
        self.q_adam = fastnets.StackedAdam([a.optimizer for a in agents], self.q)
        self.curious = [i for i, m in enumerate(members) if stacks_curiosity(m.config, m.spec.reward)]
        self.alone = [i for i, m in enumerate(members)  # RND, ICM: reward and update per run
                      if m.run.curiosity is not None and i not in self.curious]
        self.fm = self.fm_adam = None
        if self.curious:
            models = [members[i].run.curiosity for i in self.curious]
            self.fm = fastnets.StackedMLP([c.model.layers for c in models])
            self.fm_adam = fastnets.StackedAdam([c.optimizer for c in models], self.fm)
            # The model inputs of this tick's transitions, one row per curiosity member.
            self.fm_input = np.zeros((len(models), 1, models[0].model.sizes[0]), np.float32)
        config = members[0].config
        k, b, n = len(members), config.agent.batch_size, config.env.n_beams
        self.batch = {"obs": np.zeros((k, b, n), np.float32), "action": np.zeros((k, b), np.int64),
                      "reward": np.zeros((k, b), np.float32),
                      "next_obs": np.zeros((k, b, n), np.float32),
                      "done": np.zeros((k, b), np.float32)}
        self.gamma, self.loss = config.agent.gamma, config.agent.loss
        self.target_kind = config.agent.target

    def tick(self) -> list[tuple[Member, dict]]:
        """One env step of every member, then one update; returns (member, row) of the
        episodes that ended. Members that finished their episodes leave the population."""
        steps = []
        for member in self.members:
            if member.obs is None:
                member.begin_episode()
            action = member.act()
            steps.append((action, *member.run.env.step(action)))
        r_int = self._intrinsic_rewards(steps)
        for member, (action, next_obs, reward, terminated, _, _), r in zip(self.members, steps, r_int):
            member.store(action, reward, next_obs, terminated, r)
        self._learn()
        ended = []
        for member, (_, next_obs, _, terminated, truncated, info) in zip(self.members, steps):
            row = member.end_step(next_obs, terminated, truncated, info)
            if row is not None:
                ended.append((member, row))
        if any(m.done for m in self.members):
            self.members = [m for m in self.members if not m.done]
            self._stack()
        return ended

    def _intrinsic_rewards(self, steps) -> list[float]:
        """The raw intrinsic reward of every curiosity member's transition: one forward pass of
        the stacked forward models, each RND or ICM module alone (NaN for the others)."""
        r_int = [math.nan] * len(self.members)
        for i in self.alone:
            member = self.members[i]
            r_int[i] = member.run.curiosity.intrinsic_reward(member.obs, steps[i][0], steps[i][1])
        if not self.curious:
            return r_int
        model = self.members[self.curious[0]].run.curiosity.model
        next_obs = np.stack([steps[i][1] for i in self.curious])
        obs = np.stack([self.members[i].obs for i in self.curious])[:, None]
        action = np.array([steps[i][0] for i in self.curious])[:, None]
        model_input = forward_model_input(obs, action, model.n_actions,  # as Curiosity's
                                          out=torch.from_numpy(self.fm_input))
        pred = self.fm.predict(model_input)[:, 0]
        error = self.members[self.curious[0]].config.curiosity.error
        for i, value in zip(self.curious, prediction_error(pred, torch.from_numpy(next_obs),
                                                           error).tolist()):
            r_int[i] = value
        return r_int

    def _learn(self) -> None:
        """One update of every member whose memory holds a batch: batched when all do (the
        usual case), else each ready member alone, with the same numbers."""
        ready = [m.ready for m in self.members]
        if not all(ready):
            for member, is_ready in zip(self.members, ready):
                if is_ready:
                    member.learn_alone()
            return
        batch_size = self.batch["obs"].shape[1]
        for row, member in enumerate(self.members):
            _sample_into(member.run.buffer, batch_size, self.batch, row)
        batch = {name: torch.from_numpy(array) for name, array in self.batch.items()}
        for member, loss in zip(self.members, self._update_q(batch)):
            member.sums.add_losses(loss, None)
        if self.curious:
            for i, loss in zip(self.curious, self._update_forward_models(batch)):
                self.members[i].sums.add_losses(None, loss)
        for i in self.alone:  # the member's own batch, as ReplayBuffer.sample gives it
            member_batch = Batch(*(batch[name][i] for name in Batch._fields))
            self.members[i].sums.add_losses(None, self.members[i].run.curiosity.update(member_batch))

    def _update_q(self, batch: dict) -> list[float]:
        """The TD step of every member at once (`agent.fast_q_update`, as DDQNAgent takes it alone);
        returns each one's TD loss."""
        target = td_target(self.target_kind, self.q, self.q_target, batch["reward"],
                           batch["next_obs"], batch["done"], self.gamma)  # Eq. 7 or Eq. 6
        return fast_q_update(self.q, self.q_adam, batch["obs"], batch["action"], target,
                             self.loss).tolist()

    def _update_forward_models(self, batch: dict) -> list[float]:
        """The forward-model step of every curiosity member at once
        (`curiosity.fast_forward_model_update`, as Curiosity takes it alone); returns their losses."""
        obs, action, next_obs = batch["obs"], batch["action"], batch["next_obs"]
        if len(self.curious) != len(self.members):
            index = torch.tensor(self.curious)
            obs, action, next_obs = obs[index], action[index], next_obs[index]
        n_actions = self.members[self.curious[0]].run.curiosity.model.n_actions
        model_input = forward_model_input(obs, action, n_actions)
        return fast_forward_model_update(self.fm, self.fm_adam, model_input, next_obs).tolist()


# --- train ------------------------------------------------------------------------------------


def train_population(config: TrainConfig | None = None, map="map1", runs=(), progress=False,
                     overwrite: bool = False, resume: bool = False) -> list[list[dict]]:
    """Train several runs in one process, in lock step (see the module docstring); returns
    each run's log rows of this call, in the order of `runs`.

    runs: PopulationRun or tuples (reward, seed, out_dir[, config]); a run's config defaults
    to `config`. Runs may mix rewards (options.ALL_REWARDS), curiosity modules and scales and
    differ in anything but the settings of `population_checks` (observation size, network sizes, batch
    size, TD loss, gamma, TD target; the forward models' sizes and error) and must use
    backend "fast", one scan and no relabelling; otherwise ValueError in one sentence
    before anything is trained.
    Each run folder is written exactly as `train(config, map, reward, seed, out_dir)` writes
    it. resume=True goes on from each folder's checkpoint (a folder already complete is left
    as it is: no rows); overwrite=True empties the folders first. progress: one bar over all
    episodes (True, or its line number when several populations share a terminal) or none
    (False). No recorder: a recording is `train`'s.
    """
    config = config if config is not None else paper()
    specs = [PopulationRun(*spec) for spec in runs]
    specs = [spec._replace(config=spec.config or config) for spec in specs]
    check_population(specs)
    set_torch_for_small_nets()
    members = []  # a Member per run, None for a complete run that resume leaves alone
    try:
        for spec in specs:
            member = None if resume and _complete(spec, map) else Member(spec, map, overwrite, resume)
            members.append(member)
            if member is not None and member.done:  # cut after its last checkpoint
                member.run.finish()
        _run(Population([m for m in members if m is not None and not m.done]), progress)
    except KeyboardInterrupt:
        for member in members:
            if member is not None and not member.done:
                member.run.print_resume_hint(member.episode)
        raise
    finally:
        for member in members:
            if member is not None:
                member.close()
    return [member.history if member is not None else [] for member in members]


def _complete(spec: PopulationRun, map_name) -> bool:
    """True if the run's folder already holds this run, complete (checked: the same run)."""
    if spec.out_dir is None:
        return False
    folder = RunFolder(spec.out_dir)
    if not folder.is_complete():
        return False
    folder.check_same_run(run_context(spec.config, map_name, spec.reward, spec.seed))
    return True


def _run(population: Population, progress) -> None:
    """Tick until every member has finished (each keeps its rows in `history`)."""
    members = population.members
    bar = None
    # Over env steps when every member has a step budget (one step per member per tick).
    in_steps = bool(members) and all(m.config.total_steps is not None for m in members)
    if progress is not False and progress is not None:  # True, or the bar's line number
        total = (sum(m.run.steps_left for m in members) if in_steps
                 else sum(m.config.episodes - m.episode for m in members))
        bar = tqdm(total=total, unit="step" if in_steps else "ep",
                   desc=f"population of {len(members)}", dynamic_ncols=True,
                   position=0 if progress is True else int(progress))
    try:
        while population.members:
            stepping = len(population.members)
            ended = population.tick()
            if bar is not None and in_steps:
                bar.update(stepping)
            elif bar is not None and ended:
                bar.update(len(ended))
    finally:
        if bar is not None:
            bar.close()
