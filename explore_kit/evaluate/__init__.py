"""Evaluation: a policy on a fixed start set and the result files (`protocol`), the baselines
from spin to frontier, interval estimates as rliable computes them, and `compare`'s report.

It judges policies by what they do; it knows nothing of how they were trained. (The start sets
and the episode runner live in `explore_kit.world`, below it.)
"""
