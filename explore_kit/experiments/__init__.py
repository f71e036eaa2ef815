"""Experiments: the paper's reproduction, `compare` as one command (`comparison`), the curiosity
study, the benchmark (`bench` and its measures `bench_sim`, `bench_training`,
`bench_evaluation`), and the executors that run many runs at once (a local process pool or Ray).

The top of the house: only the command line imports it.
"""
