"""Learning: the networks (nets), the replay memory, Double DQN (Eq. 6, 7; agent), checkpoints, curiosity (Eq. 9), RND, ICM,
the rewards, the training loop and its `Run`, and policies.

The fast path (flat nets, populations) lives in `learn.fast`, proven equal to the plain path.
Nothing here knows of experiments or plotting.
"""
