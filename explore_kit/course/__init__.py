"""The course: the checks of the notebooks' exercises, the scoreboard and the notebooks' helpers.

It uses the library below it; it knows nothing of experiments.
"""
