"""Proximal policy optimisation (Schulman et al. 2017) for the explorer, two functions.

`advantages` is generalised advantage estimation (GAE, Schulman et al. 2016):

    delta_t = r_t + gamma V(s_{t+1}) (1 - done_t) - V(s_t)
    A_t     = delta_t + gamma lambda (1 - done_t) A_{t+1}         returns R_t = A_t + V(s_t)

`ppo_update` runs a few epochs of minibatch steps on the clipped surrogate:

    ratio   = pi(a | s) / pi_old(a | s)
    L_clip  = -mean(min(ratio A, clip(ratio, 1 - eps, 1 + eps) A))    (A normalised per minibatch)
    L       = L_clip + c_v mean((V(s) - R)^2) - c_e mean(entropy pi(. | s))

A step cut short (an episode that ran out of time) carries its bootstrap gamma V(s_last) in its
reward and done = 1, so every trace stops at an episode's end.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass(frozen=True)
class PPOSettings:
    """PPO's knobs (the usual values of Schulman et al. and of CleanRL's ppo.py)."""

    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    epochs: int = 3
    minibatch: int = 2048
    lr: float = 3e-4
    value_coef: float = 0.5
    entropy_coef: float = 0.01
    max_grad_norm: float = 0.5


def advantages(rewards: np.ndarray, values: np.ndarray, dones: np.ndarray, last_values: np.ndarray,
               gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """(advantages, returns), float32 (T, N), from rewards, values V(s_t), dones (T, N) and
    V(s_T) (N,) of the state after the rollout."""
    steps = rewards.shape[0]
    adv = np.zeros_like(rewards, dtype=np.float32)
    running = np.zeros(rewards.shape[1], dtype=np.float64)
    for t in range(steps - 1, -1, -1):
        next_value = last_values if t == steps - 1 else values[t + 1]
        keep = 1.0 - dones[t]
        delta = rewards[t] + gamma * next_value * keep - values[t]
        running = delta + gamma * lam * keep * running
        adv[t] = running
    return adv, (adv + values).astype(np.float32)


def ppo_update(net, optimizer, obs, actions, old_log_probs, adv, returns, settings: PPOSettings,
               generator: torch.Generator) -> dict:
    """Settings.epochs passes over the batch (flat tensors) in shuffled minibatches; returns the
    last pass's mean policy loss, value loss, entropy [nats] and approximate KL [nats]."""
    n = obs.shape[0]
    stats = {"policy_loss": 0.0, "value_loss": 0.0, "entropy": 0.0, "approx_kl": 0.0}
    for _ in range(settings.epochs):
        order = torch.randperm(n, generator=generator)
        sums, batches = dict.fromkeys(stats, 0.0), 0
        for start in range(0, n, settings.minibatch):
            idx = order[start:start + settings.minibatch]
            logits, value = net(obs[idx])
            log_probs = torch.log_softmax(logits, dim=-1)
            new_log_prob = log_probs.gather(1, actions[idx, None]).squeeze(1)
            ratio = torch.exp(new_log_prob - old_log_probs[idx])
            a = adv[idx]
            a = (a - a.mean()) / (a.std() + 1e-8)
            policy_loss = -torch.min(ratio * a, ratio.clamp(1 - settings.clip, 1 + settings.clip) * a).mean()
            value_loss = ((value - returns[idx]) ** 2).mean()
            entropy = -(log_probs.exp() * log_probs).sum(dim=1).mean()
            loss = policy_loss + settings.value_coef * value_loss - settings.entropy_coef * entropy
            optimizer.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), settings.max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                kl = (old_log_probs[idx] - new_log_prob).mean()
            for key, v in (("policy_loss", policy_loss), ("value_loss", value_loss),
                           ("entropy", entropy), ("approx_kl", kl)):
                sums[key] += float(v.detach())
            batches += 1
        stats = {k: v / batches for k, v in sums.items()}
    return stats
