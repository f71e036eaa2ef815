"""Showing: the paper's figures (matplotlib), the notebooks' widgets, and Rerun recordings.

It draws what runs wrote; it knows nothing of training.
"""
