"""The course: the checks of each notebook's exercises (`ex00_quickstart` ... `ex07_beyond_the_paper`,
all named in `exercises`), the scoreboard and the notebooks' helpers.

It uses the library below it; it knows nothing of experiments.
"""
