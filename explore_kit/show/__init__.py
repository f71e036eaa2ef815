"""Showing: the paper's figures (matplotlib), a comparison's figures, the notebooks' widgets, and
Rerun recordings.

It draws what runs wrote; it knows nothing of training.
"""
