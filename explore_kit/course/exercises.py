"""The checks of the notebooks' exercises, and the scoreboard that counts them.

Every exercise of `notebooks/NN_*.ipynb` is checked by one function of that notebook's module
(`explore_kit.course.ex00_quickstart` ... `ex08_explorer`), and named here,
`check_ex_NN_K(answer, ...)`, which looks at the student's own answer (a value, a function,
a policy) and at the data the notebook computed, and returns a `Verdict`, `(passed, message)`
with a deeper hint and the answer beside it: a failed try's message says what is wrong, never
what is right; the hint comes from the second failed try on, the answer only from
`show_answer("NN.K")` (which the grade then counts as shown). A check never
raises: an unchanged stub (None, or a function that raises NotImplementedError) and an answer
that crashes are reported as a failed exercise, so a notebook with every exercise undone still
runs top to bottom. `tests/test_exercises.py` feeds every check trivial and nonsense answers
(the stub, `return 1`, a constant, the right quantity in the wrong form) and asserts that they
fail, and the reference answers, which must pass.

In a notebook:

    EX = exercises.Scoreboard("01", count=4)
    EX.check(1, exercises.check_ex_01_1, turn_deg_per_step, robot, env_cfg, left_turn)
    ...
    exercises.show_answer("01.1")   # only when stuck
    EX.report()        # the last cell: "k of n exercises passed"

The checks compare with what the simulator or the library measures, not with a copy of the
answer, wherever that is possible.
"""

from __future__ import annotations

from explore_kit.course.scoreboard import (NOT_DONE, Scoreboard, Verdict, exercise_check,  # noqa: F401
                                           graded_results, show_answer)
from explore_kit.course.ex00_quickstart import check_ex_00_1, check_ex_00_2, check_ex_00_3  # noqa: F401
from explore_kit.course.ex01_environment import (measured_turn_deg, check_ex_01_1, check_ex_01_2,  # noqa: F401
                                                 check_ex_01_3, spin_area_from_start, check_ex_01_4)
from explore_kit.course.ex02_rl_loop import (check_ex_02_1, check_ex_02_2, check_ex_02_3, explorer,  # noqa: F401
                                             replay_return, check_ex_02_4)
from explore_kit.course.ex03_double_dqn import (library_targets, check_ex_03_3, expected_max_of_normals,  # noqa: F401
                                                check_ex_03_1, check_ex_03_2, check_ex_03_4, check_ex_03_5,
                                                check_ex_03_6, check_ex_03_7)
from explore_kit.course.ex04_curiosity import (check_ex_04_1, check_ex_04_2, check_ex_04_3,  # noqa: F401
                                               held_out_verdict, check_ex_04_4)
from explore_kit.course.ex05_training import (check_ex_05_1, check_ex_05_2, check_ex_05_3, check_ex_05_4)  # noqa: F401
from explore_kit.course.ex06_generalization import check_ex_06_1, check_ex_06_2, check_ex_06_3  # noqa: F401
from explore_kit.course.ex07_beyond_the_paper import (check_ex_07_1, discounted_bonus, check_ex_07_2,  # noqa: F401
                                                      check_ex_07_3)
from explore_kit.course.ex08_explorer import check_ex_08_1, check_ex_08_2  # noqa: F401

__all__ = ["Scoreboard", "NOT_DONE", "Verdict", "show_answer", "graded_results"]
