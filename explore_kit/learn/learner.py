"""The learning step of Sec. IV-A: one env transition in, one gradient step of each network out."""

from __future__ import annotations

import math

from explore_kit.learn.agent import DDQNAgent
from explore_kit.learn.replay import ReplayBuffer
from explore_kit.learn.curiosity import Curiosity
from explore_kit.learn.rewards import batch_normalize


class Learner:
    """One env transition in, one gradient step of each network out (Sec. IV-A).

    Stores (S_t, A_t, R_t, S_t+1, done) in the replay memory with R_t = R_ext + scale * R_int
    (curiosity) or R_ext (extrinsic), then, once the memory holds a batch, takes one Double DQN
    step and, with curiosity, one forward-model step on the same batch. `learner(...)` does it
    all; a population calls the parts: `intrinsic_reward` (or its own, batched), `store`,
    `ready`, `learn`.

    Beyond the paper (all off by default; issue 9): `normalizer` (rewards.IntrinsicNormalizer)
    replaces R_int by its normalised value; `coverage_env` (a stacking.StudyEnv) adds
    coverage_scale * the m² the step gained; `relabel` stores R_t without the intrinsic part
    and adds scale * R_int recomputed by the current module to every sampled batch; `n_beams`
    (observation memory) gives the curiosity module only the newest scan of a stack.
    The returned r_int (logged) is always the module's raw reward.
    """

    def __init__(self, agent: DDQNAgent, buffer: ReplayBuffer, curiosity: Curiosity | None,
                 scale: float, batch_size: int, *, normalizer=None, relabel: bool = False,
                 coverage_env=None, coverage_scale: float = 0.0, n_beams: int | None = None):
        self.agent, self.buffer, self.curiosity = agent, buffer, curiosity
        self.scale, self.batch_size = scale, batch_size
        self.normalizer, self.relabel = normalizer, relabel
        self.coverage_env, self.coverage_scale, self.n_beams = coverage_env, coverage_scale, n_beams
        self.study = normalizer is not None or relabel or coverage_env is not None

    def _scan(self, obs):
        """The newest scan of an observation (all of it without observation memory)."""
        return obs if self.n_beams is None else obs[..., -self.n_beams:]

    def _scans(self, batch):
        """The batch with only the newest scan of each stacked observation (memory > 1)."""
        if self.n_beams is None:
            return batch
        return batch._replace(obs=self._scan(batch.obs), next_obs=self._scan(batch.next_obs))

    def _stored_reward(self, reward: float, r_int: float) -> float:
        """R_t as stored with the options beyond the paper (see the class docstring)."""
        total = reward
        if self.coverage_env is not None:
            total = total + self.coverage_scale * self.coverage_env.gain_m2
        if self.curiosity is not None and self.relabel:
            if self.normalizer is not None:
                self.normalizer.observe(r_int)  # counted once, when collected
        elif self.curiosity is not None:
            normalized = r_int if self.normalizer is None else self.normalizer(r_int)
            total = total + self.scale * normalized
        return total

    def stored_reward(self, reward: float, r_int: float) -> float:
        """R_t as the replay memory stores it: R_ext + scale * R_int, R_ext alone without
        curiosity (r_int NaN), or with the options beyond the paper. Call it once per
        transition: a normaliser counts every call."""
        if self.study:
            return self._stored_reward(reward, r_int)
        return reward + self.scale * r_int if self.curiosity is not None else reward

    def intrinsic_reward(self, obs, action: int, next_obs) -> float:
        """The curiosity module's raw reward of a transition (NaN without curiosity)."""
        if self.curiosity is None:
            return math.nan
        return self.curiosity.intrinsic_reward(self._scan(obs), action, self._scan(next_obs))

    def store(self, obs, action: int, reward: float, next_obs, terminated: bool,
              r_int: float) -> None:
        """The transition into the replay memory, with R_t from `stored_reward`."""
        self.buffer.add(obs, action, self.stored_reward(reward, r_int), next_obs, terminated)

    @property
    def ready(self) -> bool:
        """True once the replay memory holds a batch: from then on every step learns."""
        return len(self.buffer) >= self.batch_size

    def learn(self) -> tuple[float, float | None]:
        """One gradient step of the Q-network and of the curiosity module (if any) on one
        sampled batch; returns (loss_q, loss_f), loss_f None without curiosity."""
        batch = self.buffer.sample(self.batch_size)
        if self.relabel and self.curiosity is not None:
            fresh = self.curiosity.intrinsic_rewards(self._scan(batch.obs), batch.action,
                                                     self._scan(batch.next_obs))
            batch = batch._replace(reward=batch.reward + self.scale * batch_normalize(
                self.normalizer, fresh))
        loss_q = self.agent.update(batch)
        loss_f = self.curiosity.update(self._scans(batch)) if self.curiosity is not None else None
        return loss_q, loss_f

    def __call__(self, obs, action, reward, next_obs, terminated):
        """Store the transition and, once the memory holds a batch, learn; returns
        (r_int, loss_q, loss_f), the losses None before the first update."""
        r_int = self.intrinsic_reward(obs, action, next_obs)
        self.store(obs, action, reward, next_obs, terminated, r_int)
        if not self.ready:
            return r_int, None, None
        return (r_int, *self.learn())
