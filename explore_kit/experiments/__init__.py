"""Experiments: the paper's reproduction, the curiosity study, the benchmark, and the executors
that run many runs at once (a local process pool or Ray).

The top of the house: only the command line imports it.
"""
