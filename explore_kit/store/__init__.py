"""Storage: a run's folder on disk (atomic checkpoints, the lock, resume), its CSV logs, where a
reproduction's files go (`layout`), what made a folder (`manifest`) and the committed reference
run in `results/`.

Files and their names only; no RL logic.
"""
