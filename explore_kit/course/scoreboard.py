"""The scoreboard of a notebook's exercises, and what every check shares.

`exercise_check` wraps a check so that it never raises (an unchanged stub or a crashing answer
is a failed exercise); `Scoreboard` runs a notebook's checks and counts them; `choice_error`,
`check_prediction`, `is_int` and `is_number` are the small tests the checks of every notebook use.
"""

from __future__ import annotations

import functools
import math
from typing import Callable

import numpy as np

NOT_DONE = "not done yet: fill in the stub, then run this cell again"


def exercise_check(fn: Callable) -> Callable:
    """Wrap a check so that it never raises: a NotImplementedError (the stub) or any other
    error of the student's code becomes (False, message)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            passed, message = fn(*args, **kwargs)
        except NotImplementedError:
            return False, NOT_DONE
        except Exception as error:  # the student's code crashed: report, do not stop the notebook
            return False, f"your answer raised {type(error).__name__}: {error}"
        return bool(passed), str(message)
    wrapper.is_exercise_check = True
    return wrapper


class Scoreboard:
    """The exercises of one notebook: `check` runs one check and prints its verdict, `report`
    prints "k of n exercises passed"."""

    def __init__(self, notebook: str, count: int):
        self.notebook, self.count = str(notebook), int(count)
        self.results: dict[int, tuple[bool, str]] = {}

    def check(self, number: int, check: Callable, *args, **kwargs) -> bool:
        passed, message = exercise_check(check)(*args, **kwargs)
        self.results[int(number)] = (passed, message)
        print(f"Exercise {number}: {'PASSED' if passed else 'not passed'}: {message}")
        return passed

    @property
    def passed(self) -> int:
        return sum(ok for ok, _ in self.results.values())

    def report(self) -> tuple[int, int]:
        """Print and return (k, n): how many of the notebook's n exercises passed."""
        lines = [f"{self.notebook}: {self.passed} of {self.count} exercises passed"]
        for number in range(1, self.count + 1):
            ok, message = self.results.get(number, (False, "its check cell has not run"))
            lines.append(f"  exercise {number}: {'passed' if ok else 'not passed'} ({message})")
        print("\n".join(lines))
        return self.passed, self.count


def choice_error(answer, choices) -> str | None:
    """Why `answer` is not yet one of `choices` (the stub's None, or another word), or None."""
    if answer is None:
        return NOT_DONE
    if answer not in choices:
        names = [repr(c) for c in choices]
        return f"{answer!r}: answer {', '.join(names[:-1])} or {names[-1]}"
    return None


def check_prediction(answer, choices, measured: str, source: str) -> tuple[bool, str]:
    """A predicted word (one of `choices`) against what was measured; `source` says who
    measured it ("the experiment says")."""
    error = choice_error(answer, choices)
    if error:
        return False, error
    if answer != measured:
        return False, f"you predicted {answer!r}; {source} {measured!r}"
    return True, f"{source} {measured!r}"


def is_int(x) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def is_number(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(x)
