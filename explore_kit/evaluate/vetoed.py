"""Any policy behind the frontier explorer's safety veto: "explorer+veto" in `explore-kit compare`.

A learned explorer that collides in most episodes (its reward only charges a crash once)
might explore more if something stopped it short of the walls. `VetoedPolicy` asks its
policy for an action, then lets the frontier explorer's veto (`FrontierPolicy.veto`: the
body's footprint, the scan and the veto's own map of the scans, a look-ahead of `horizon`
steps) replace it when the robot could not go on clear of every wall after it. Nothing is
learned or tuned: the veto is the frontier explorer's, with its settings.

    policy = VetoedPolicy(load_explorer_policy("results/explorer/seed0/best.pt"))
    run_test_episode(env, policy, start)

The wrapped policy is told the action taken (its `last_action`, where it has one), since a
learned explorer sees its last actions in its input.
"""

from __future__ import annotations

import numpy as np

from explore_kit.config import EnvConfig
from explore_kit.evaluate.baselines import LEFT, RIGHT, FrontierPolicy
from explore_kit.world.episodes import Policy

VETO_SUFFIX = "+veto"
"""A --policies word ending so ('results/explorer+veto', 'reflex+veto') runs behind the veto."""


def roomier_side(obs) -> int:
    """LEFT or RIGHT: the half of the scan (beams run from right to left) with more room."""
    ranges = np.asarray(obs, dtype=np.float64)
    half = len(ranges) // 2
    return LEFT if ranges[half:].mean() >= ranges[:half].mean() else RIGHT


class VetoedPolicy(Policy):
    """`policy`'s actions, each replaced by the safety veto's when it would lead into a wall."""

    def __init__(self, policy: Policy, config: EnvConfig | None = None):
        self.policy = policy
        self.guard = FrontierPolicy(config)
        self.name = getattr(policy, "name", "policy") + VETO_SUFFIX
        self.vetoes = 0
        """Actions replaced in the current episode."""

    def reset(self, seed: int) -> None:
        self.policy.reset(seed)
        self.guard.reset(seed)
        self.vetoes = 0

    def act(self, obs, pose) -> int:
        wanted = self.policy.act(obs, pose)
        action = self.guard.veto(wanted, obs, pose, toward=roomier_side(obs))
        self.vetoes += action != wanted
        if hasattr(self.policy, "last_action"):
            self.policy.last_action = action  # what was done, not what was asked
        return action
