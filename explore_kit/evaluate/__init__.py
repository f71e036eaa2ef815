"""Evaluation: the one test protocol (fixed starts, one episode's metrics), the baselines from
spin to frontier, interval estimates as rliable computes them, and `compare`.

It judges policies by what they do; it knows nothing of how they were trained.
"""
