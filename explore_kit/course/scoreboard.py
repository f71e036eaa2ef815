"""The scoreboard of a notebook's exercises, and what every check shares.

A check returns a `Verdict`: `(passed, message)`, and beside it what a wrong try does not show,
a deeper `hint` (printed from the second failed try on) and the `answer` (printed only on
request, by `show_answer("02.4")` or `EX.show_answer(4)`). A failure message says what is wrong
with the student's answer, never what the right one is.

`exercise_check` wraps a check so that it never raises (an unchanged stub or a crashing answer
is a failed exercise); `Scoreboard` runs a notebook's checks, counts them and keeps every result
for `graded_results` (what `explore-kit grade` reads); `wrong`, `choice_error`,
`check_prediction`, `is_int` and `is_number` are the small tests the checks of every notebook use.
"""

from __future__ import annotations

import functools
import math
from typing import Callable

import numpy as np

NOT_DONE = "not done yet: fill in the stub, then run this cell again"
NO_ANSWER = "no answer recorded for this exercise: run its check cell first"


class Verdict(tuple):
    """`(passed, message)` as a tuple, so `passed, message = check(...)` unpacks it, with three
    attributes: `hint` (a deeper hint, or None), `answer` (the right answer in words, shown only
    on request) and `attempted` (False for an unchanged stub)."""

    def __new__(cls, passed: bool, message: str, hint: str | None = None, answer: str | None = None,
                attempted: bool | None = None):
        self = super().__new__(cls, (bool(passed), str(message)))
        self.hint, self.answer = hint, answer
        self.attempted = (message != NOT_DONE) if attempted is None else bool(attempted)
        return self

    @property
    def passed(self) -> bool:
        return self[0]

    @property
    def message(self) -> str:
        return self[1]


def wrong(message: str, hint: str | None = None, answer: str | None = None) -> Verdict:
    """A failed try: `message` says what is wrong (never the right answer), `hint` goes deeper,
    `answer` is shown only when the student asks for it."""
    return Verdict(False, message, hint, answer)


def exercise_check(fn: Callable) -> Callable:
    """Wrap a check so that it never raises and always returns a Verdict: a NotImplementedError
    (the stub) or any other error of the student's code becomes a failed try."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs) -> Verdict:
        try:
            result = fn(*args, **kwargs)
        except NotImplementedError:
            return Verdict(False, NOT_DONE)
        except Exception as error:  # the student's code crashed: report, do not stop the notebook
            return Verdict(False, f"your answer raised {type(error).__name__}: {error}", attempted=True)
        if isinstance(result, Verdict):
            return result
        passed, message = result
        return Verdict(passed, message)
    wrapper.is_exercise_check = True
    return wrapper


_BOARDS: dict[str, "Scoreboard"] = {}   # notebook -> its latest scoreboard, for show_answer


class Scoreboard:
    """The exercises of one notebook: `check` runs one check and prints its verdict (and, from
    the second failed try on, a deeper hint), `show_answer` prints an exercise's answer on
    request, `report` prints "k of n exercises passed"."""

    def __init__(self, notebook: str, count: int):
        self.notebook, self.count = str(notebook), int(count)
        self.results: dict[int, Verdict] = {}
        self.tries: dict[int, int] = {}
        self.shown: set[int] = set()     # exercises whose answer was shown before they passed
        _BOARDS[self.notebook] = self

    def check(self, number: int, check: Callable, *args, **kwargs) -> bool:
        number = int(number)
        verdict = exercise_check(check)(*args, **kwargs)
        self.results[number] = verdict
        failed_tries = self.tries.get(number, 0) + (not verdict.passed and verdict.attempted)
        self.tries[number] = failed_tries
        print(f"Exercise {number}: {'PASSED' if verdict.passed else 'not passed'}: {verdict.message}")
        if not verdict.passed and verdict.attempted:
            if failed_tries >= 2 and verdict.hint:
                print(f"  hint: {verdict.hint}")
            if failed_tries >= 2 and verdict.answer:
                print(f"  still stuck? show_answer(\"{self.notebook}.{number}\") shows the answer "
                      f"(the grade then counts it as shown)")
        return verdict.passed

    def show_answer(self, number: int) -> str:
        """Print and return exercise `number`'s answer, and remember it if the exercise has not
        passed yet (the grade then scores it 0)."""
        verdict = self.results.get(int(number))
        text = verdict.answer if verdict is not None and verdict.answer else None
        if text is None:
            text = NO_ANSWER if verdict is None else "this check has no answer to show: its messages say all"
        elif not verdict.passed:   # shown before it passed: the grade scores it 0
            self.shown.add(int(number))
        print(f"Exercise {self.notebook}.{number}, the answer: {text}")
        return text

    @property
    def passed(self) -> int:
        return sum(v.passed for v in self.results.values())

    def report(self) -> tuple[int, int]:
        """Print and return (k, n): how many of the notebook's n exercises passed."""
        lines = [f"{self.notebook}: {self.passed} of {self.count} exercises passed"]
        for number in range(1, self.count + 1):
            verdict = self.results.get(number)
            ok, message = verdict if verdict is not None else (False, "its check cell has not run")
            lines.append(f"  exercise {number}: {'passed' if ok else 'not passed'} ({message})")
        print("\n".join(lines))
        return self.passed, self.count

    def graded(self) -> list[dict]:
        """One dict per exercise whose check ran: number, passed, attempted, answer_shown, message."""
        return [{"number": n, "passed": v.passed, "attempted": v.attempted,
                 "answer_shown": n in self.shown, "message": v.message}
                for n, v in sorted(self.results.items())]


def show_answer(exercise: str) -> str:
    """Print the answer of an exercise named "NN.K" (notebook NN, exercise K), e.g. "02.4"."""
    notebook, _, number = str(exercise).partition(".")
    if not number.isdigit():
        raise ValueError(f"{exercise!r} is not an exercise name such as \"02.4\"")
    board = _BOARDS.get(notebook)
    if board is None:
        raise ValueError(f"no scoreboard of notebook {notebook!r} in this kernel: run its first cells")
    return board.show_answer(int(number))


def graded_results() -> dict[str, dict]:
    """Every scoreboard of this kernel: {notebook: {"count": n, "exercises": board.graded()}}."""
    return {name: {"count": b.count, "exercises": b.graded()} for name, b in _BOARDS.items()}


def choice_error(answer, choices) -> str | None:
    """Why `answer` is not yet one of `choices` (the stub's None, or another word), or None."""
    if answer is None:
        return NOT_DONE
    if isinstance(answer, str) and answer.strip().lower() in choices and answer not in choices:
        return f"{answer!r}: write it exactly as one of {', '.join(repr(c) for c in choices)}"
    if answer not in choices:
        names = [repr(c) for c in choices]
        return f"{answer!r}: answer {', '.join(names[:-1])} or {names[-1]}"
    return None


def check_prediction(answer, choices, measured: str, source: str, hint: str | None = None):
    """A predicted word (one of `choices`) against what was measured; `source` says who
    measured it ("the experiment says"). A wrong prediction is told so, not told the word."""
    error = choice_error(answer, choices)
    if error:
        return False, error
    if answer != measured:
        return wrong(f"{answer!r} is not what was measured; look again at the measurement above",
                     hint=hint, answer=f"{source} {measured!r}")
    return True, f"{source} {measured!r}"


def is_int(x) -> bool:
    return isinstance(x, (int, np.integer)) and not isinstance(x, bool)


def is_number(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(x)
