"""Torch settings for the kit's small networks: the one place they are made."""

from __future__ import annotations

import torch


def set_torch_for_small_nets() -> None:
    """One thread and denormals flushed to zero, for 64-unit nets.

    One thread: on matrices this small extra threads cost more than they give, and on a busy
    machine a thread waiting for a core stalls every op. Denormals flushed: with zero gradients
    (dead ReLU units) Adam's first moment decays into denormal floats and, by rounding, stays
    there; the CPU handles those many times slower. Both change floating-point results, so both
    are part of what makes a seed give the same log byte for byte.
    """
    torch.set_num_threads(1)
    torch.set_flush_denormal(True)
