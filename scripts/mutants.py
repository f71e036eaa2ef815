"""`make mutants`: break the code that trains the policies one line at a time and expect the
tests to notice.

Each mutant is a one-line change to the library that a slip of the keyboard could make, in the
code that trained every policy in results/: the Double DQN target (Eq. 7) and the DQN target
(Eq. 6), the TD loss and its hand-written gradient, the fast nets' backward pass, the forward
model's error (Eq. 9), the population's batched update, epsilon, the target sync, gamma, the
collision reward and the intrinsic reward's scale.

A mutant names its line by content, not by place: the line (compared without its indentation)
must occur exactly once in the whole explore_kit package, wherever a refactor has moved it.
If it occurs nowhere or more than once the script says which mutant and stops, so that the list
follows the code instead of silently testing nothing.

For each mutant the library, tests and maps are copied to a temporary folder, the line is
changed there (the checkout is never touched), the changed file must still compile, and the
mutant's own few test files or test ids (the fastest ones that should catch it) run against
the copy with -x. Caught means a test failed (pytest's exit status 1), and not by a NameError
(a replacement naming what its module does not import breaks the code, not a rule). Alongside
the mutants, the union of those tests runs once on an unchanged copy: it must pass, or no
"caught" would mean anything. Everything starts from one snapshot of the checkout, taken when
the script starts, so edits made in the checkout meanwhile change nothing. Two mutants run at
a time (--jobs).

    .venv/bin/python scripts/mutants.py             # all of them (make mutants)
    .venv/bin/python scripts/mutants.py --list      # each mutant, where its line is now
    .venv/bin/python scripts/mutants.py --only eq7  # the mutants whose name contains "eq7"

Exit status: 0 if every mutant was caught, 1 if one was missed (a hole in the tests: write a
test that catches it), 2 if a line is gone, a mutant does not compile or fails by a
NameError, or the unchanged tests fail.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "explore_kit"
TIMEOUT_S = 600
"""A mutant whose tests run longer than this is counted as caught (it hangs them)."""
NEVER_IN_A_COPY = ["tests/test_protocol.py::test_every_mutant_of_make_mutants_still_matches_one_line_of_the_library"]
"""Tests about the checkout itself, deselected in the copies (there this script is absent and
the mutated line is, by design, not the original: they would "catch" every mutant)."""

T_AGENT = "tests/test_agent.py"
T_PROTOCOL = "tests/test_protocol.py"
T_POPULATION = "tests/test_population.py"
T_FASTNETS = "tests/test_fastnets.py"
T_CURIOSITY = "tests/test_curiosity.py"
T_GUARDS = "tests/test_mutant_guards.py"
MIXED_POPULATION = f"{T_POPULATION}::test_a_mixed_population_writes_what_each_run_writes_alone"
"""Runs in a population against the same runs alone, byte for byte: the population's catch-all."""


class Mutant(NamedTuple):
    name: str
    """What the slip does; also what --only matches."""
    line: str
    """The line as it is in the library, compared without its leading and trailing spaces."""
    replacement: str
    """The changed line, without indentation (the original line's is kept)."""
    tests: tuple[str, ...]
    """Test files or test ids (file::name) that should catch it, the fastest first."""


CATALOGUE = [
    # Eq. 7 and Eq. 6: written once (agent.py), for the torch path, the fast path and the population.
    Mutant("eq7: the target net picks the next action (online and target swapped in the argmax)",
           "best_next_action = online_net.predict(next_obs).argmax(dim=-1, keepdim=True)",
           "best_next_action = target_net.predict(next_obs).argmax(dim=-1, keepdim=True)",
           (f"{T_AGENT}::test_double_dqn_target_matches_eq7_by_hand_and_differs_from_eq6",
            f"{T_AGENT}::test_agent_td_target_is_eq7_with_its_own_nets")),
    Mutant("eq7, population: its online and target stacks swapped where it calls the target",
           'target = td_target(self.target_kind, self.q, self.q_target, batch["reward"],',
           'target = td_target(self.target_kind, self.q_target, self.q, batch["reward"],',
           (f"{T_GUARDS}::test_the_population_update_is_the_agents_update_on_every_row", MIXED_POPULATION)),
    Mutant("eq6: the DQN target takes the min over next actions instead of the max",
           "next_value = target_net.predict(next_obs).max(dim=-1).values",
           "next_value = target_net.predict(next_obs).min(dim=-1).values",
           (f"{T_AGENT}::test_double_dqn_target_matches_eq7_by_hand_and_differs_from_eq6",)),
    Mutant("gamma: the agent discounts with 1.0 instead of config.gamma",
           "self.obs_dim, self.n_actions, self.gamma = int(obs_dim), int(n_actions), config.gamma",
           "self.obs_dim, self.n_actions, self.gamma = int(obs_dim), int(n_actions), 1.0",
           (f"{T_AGENT}::test_agent_td_target_is_eq7_with_its_own_nets",)),
    # The TD loss and its gradient.
    Mutant("td loss: huber replaced by the squared error",
           "return F.huber_loss(q, target, delta=1.0)",
           "return F.mse_loss(q, target)",
           (f"{T_AGENT}::test_td_loss_by_hand",)),
    Mutant("td loss, K runs at once (population): huber replaced by the squared error",
           'return F.huber_loss(q, target, delta=1.0, reduction="none").mean(dim=1)',
           'return F.mse_loss(q, target, reduction="none").mean(dim=1)',
           (f"{T_GUARDS}::test_the_population_update_is_the_agents_update_on_every_row", MIXED_POPULATION)),
    Mutant("td loss, fast gradient: the error's sign flipped (gradient ascent on the loss)",
           "error = q - target",
           "error = target - q",
           (f"{T_FASTNETS}::test_td_loss_grad_matches_autograd",)),
    # The fast nets' hand-written backward pass.
    Mutant("fast nets, backward: the ReLU' factor missing from dL/dz",
           "grad.mul_(layer_input.sign())  # h = ReLU(z) >= 0, so sign(h) is ReLU'(z)",
           "pass  # ReLU'(z) forgotten",
           (f"{T_FASTNETS}::test_hand_written_backward_matches_autograd",)),
    Mutant("fast nets, backward: dL/db the batch mean instead of the batch sum",
           "torch.sum(grad, dim=0, out=self.bias_grads[index])",
           "torch.mean(grad, dim=0, out=self.bias_grads[index])",
           (f"{T_FASTNETS}::test_hand_written_backward_matches_autograd",)),
    Mutant("fast nets, stacked backward (population): the ReLU' factor missing",
           "grad.mul_(layer_input.sign())",
           "pass  # ReLU'(z) forgotten",
           (f"{T_POPULATION}::test_stacked_ops_give_each_nets_own_bits",)),
    Mutant("eq9, fast forward-model gradient: its sign flipped (next - prediction)",
           "difference = activations[-1] - next_obs",
           "difference = next_obs - activations[-1]",
           (f"{T_FASTNETS}::test_200_curiosity_updates_agree_between_the_backends",)),
    Mutant("eq9, forward-model loss of K runs at once (population): every run logs all K runs' mean",
           "losses = difference.square().mean(dim=(1, 2)) if stacked else difference.square().mean()",
           "losses = difference.square().mean().expand(len(difference)) if stacked else difference.square().mean()",
           (f"{T_GUARDS}::test_the_population_update_is_the_agents_update_on_every_row", MIXED_POPULATION)),
    # Eq. 9: the intrinsic reward.
    Mutant("eq9: the squared error summed over the beams instead of averaged",
           "return difference.square().mean(dim=-1)",
           "return difference.square().sum(dim=-1)",
           (f"{T_CURIOSITY}::test_prediction_error_mse_and_signed_by_hand",)),
    Mutant("eq9: the absolute error instead of the squared error",
           "return difference.square().mean(dim=-1)",
           "return difference.abs().mean(dim=-1)",
           (f"{T_CURIOSITY}::test_prediction_error_mse_and_signed_by_hand",)),
    Mutant("eq9: the error's sign flipped (target - prediction)",
           "difference = pred - target",
           "difference = target - pred",
           (f"{T_CURIOSITY}::test_prediction_error_mse_and_signed_by_hand",)),
    # The intrinsic reward's scale.
    Mutant("intrinsic scale, train: the stored reward adds r_int unscaled",
           "return reward + self.scale * r_int if self.curiosity is not None else reward",
           "return reward + r_int if self.curiosity is not None else reward",
           (f"{T_PROTOCOL}::test_the_stored_reward_is_extrinsic_plus_scale_times_intrinsic",)),
    Mutant("intrinsic scale, population: a member stores r_ext + r_int, unscaled",
           "self.run.learner.store(self.obs, action, reward, next_obs, terminated, r_int)",
           "self.run.buffer.add(self.obs, action, reward if math.isnan(r_int) else reward + r_int, next_obs, terminated)",
           (f"{T_GUARDS}::test_a_population_member_stores_what_train_stores", MIXED_POPULATION)),
    # Truncated is not terminal.
    Mutant("done, train: a truncated step is stored as terminal",
           "r_int, loss_q, loss_f = learner(obs, action, reward, next_obs, terminated)",
           "r_int, loss_q, loss_f = learner(obs, action, reward, next_obs, terminated or truncated)",
           (f"{T_PROTOCOL}::test_truncated_transitions_are_stored_as_not_done_and_collisions_as_done",)),
    Mutant("done, population: a member stores a truncated step as terminal",
           "member.store(action, reward, next_obs, terminated, r)",
           "member.store(action, reward, next_obs, terminated or steps[self.members.index(member)][4], r)",
           (f"{T_GUARDS}::test_a_population_member_stores_what_train_stores", MIXED_POPULATION)),
    # Epsilon.
    Mutant("epsilon: the schedule is not clamped after the decay (epsilon goes below epsilon_end)",
           "progress = min(1.0, episode / config.epsilon_decay_episodes)",
           "progress = episode / config.epsilon_decay_episodes",
           ("tests/test_train.py::test_epsilon_schedule_is_linear_then_flat",)),
    Mutant("epsilon, train: every action taken with epsilon 0",
           "return lambda obs: run.agent.act(obs, run.epsilon_at(next(step)), run.rng)",
           "return lambda obs: run.agent.act(obs, 0.0, run.rng)",
           (f"{T_PROTOCOL}::test_epsilon_follows_epsilon_at_in_every_action_and_in_the_log",)),
    Mutant("epsilon, population: every action takes episode 0's epsilon",
           "epsilon = self.run.epsilon_at(self.step)",
           "epsilon = self.config.agent.epsilon_start",
           (f"{T_GUARDS}::test_a_population_member_stores_what_train_stores", MIXED_POPULATION)),
    # The target sync.
    Mutant("target sync: never sync the target net",
           "if (episode + 1) % config.agent.target_sync_episodes == 0:",
           "if False:",
           (f"{T_PROTOCOL}::test_the_target_net_syncs_every_target_sync_episodes_and_only_then",)),
    Mutant("target sync: one episode early ((episode + 1) -> episode)",
           "if (episode + 1) % config.agent.target_sync_episodes == 0:",
           "if episode % config.agent.target_sync_episodes == 0:",
           (f"{T_PROTOCOL}::test_the_target_net_syncs_every_target_sync_episodes_and_only_then",)),
    Mutant("target sync, population: the sync replaces the target net (a new copy) instead of "
           "copying the weights into it, so the stacked target nets go stale",
           "self.target.load_state_dict(self.online.state_dict())",
           "import copy; self.target = copy.deepcopy(self.online)",
           (f"{T_GUARDS}::test_the_population_target_nets_follow_every_sync", MIXED_POPULATION)),
    Mutant("target sync reversed: the online net gets the target's weights (w <- w')",
           "self.target.load_state_dict(self.online.state_dict())",
           "self.online.load_state_dict(self.target.state_dict())",
           (f"{T_PROTOCOL}::test_every_network_changes_during_training",)),
    # The replay memory and acting.
    Mutant("replay memory: every transition stored as not done (collisions bootstrap)",
           "self.done[i] = float(terminated)",
           "self.done[i] = 0.0",
           (f"{T_AGENT}::test_replay_buffer_wraps_around_and_caps_its_length",)),
    Mutant("epsilon-greedy: a random action with probability 1 - epsilon instead of epsilon",
           "if rng.random() < epsilon:",
           "if rng.random() > epsilon:",
           (f"{T_AGENT}::test_act_is_greedy_at_epsilon_zero_and_random_at_one",)),
    # The extrinsic reward and the policy files.
    Mutant("collision reward: a collision pays +100 instead of -100",
           "return config.collision_reward if collided else 0.0",
           "return -config.collision_reward if collided else 0.0",
           ("tests/test_env.py::test_driving_into_a_wall_gives_minus_100_and_terminates",)),
    Mutant("best.pt saved after every episode",
           "folder.log_episode(row)",
           "folder.log_episode(row); folder.save_policy(BEST_FILE, self.agent)",
           (f"{T_PROTOCOL}::test_best_pt_holds_the_weights_the_selection_rules_picked",)),
]


# --- where the lines are ----------------------------------------------------------------------


def occurrences(root: Path, line: str) -> list[tuple[str, int, str]]:
    """(file relative to root, line number from 1, the line as written) of every line under
    root/explore_kit whose content without leading and trailing spaces is `line`'s."""
    wanted, found = line.strip(), []
    for path in sorted((root / PACKAGE).rglob("*.py")):
        for number, current in enumerate(path.read_text().split("\n"), start=1):
            if current.strip() == wanted:
                found.append((path.relative_to(root).as_posix(), number, current))
    return found


def problem(mutant: Mutant, found: list) -> str | None:
    """Why the mutant cannot be applied (its line gone or not unique), or None."""
    if len(found) == 1:
        return None
    where = ", ".join(f"{file}:{number}" for file, number, _ in found) or "nowhere"
    return (f"mutant {mutant.name!r}: its line occurs {len(found)} times in {PACKAGE}/ "
            f"({where}), not once: {mutant.line.strip()!r}. The code moved or changed: update "
            f"the mutant in scripts/mutants.py to the line as it is now.")


def _indented(original: str, replacement: str) -> str:
    return original[: len(original) - len(original.lstrip())] + replacement.strip()


def _as_listed(mutant: Mutant) -> tuple[str, str, str, str]:
    found = occurrences(ROOT, mutant.line)
    if len(found) != 1:
        return mutant.name, f"{PACKAGE} (the line is not there once)", mutant.line, mutant.replacement
    file, _, line = found[0]
    return mutant.name, file, line, _indented(line, mutant.replacement)


MUTANTS = [_as_listed(mutant) for mutant in CATALOGUE]
"""(name, file, line, replacement) of every mutant as the checkout is now: the file where the
line is, the line and its replacement as written there, indentation included (the form
tests/test_protocol.py checks)."""


# --- running -------------------------------------------------------------------------------------


def copy_project(source: Path, folder: Path) -> Path:
    """The package, tests, maps and pyproject.toml of `source` copied into `folder`."""
    for part in (PACKAGE, "tests", "maps"):
        shutil.copytree(source / part, folder / part, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(source / "pyproject.toml", folder)
    return folder


def mutate(copy: Path, mutant: Mutant) -> str | None:
    """Apply the mutant to the copy; why not (see `problem`, or a compile error), or None."""
    found = occurrences(copy, mutant.line)
    if problem(mutant, found):
        return problem(mutant, found)
    file, number, line = found[0]
    path = copy / file
    lines = path.read_text().split("\n")
    lines[number - 1] = _indented(line, mutant.replacement)
    path.write_text("\n".join(lines))
    try:
        compile(path.read_text(), str(path), "exec")
    except SyntaxError as error:
        return f"mutant {mutant.name!r} does not compile in {file}: {error}"
    return None


def run_tests(copy: Path, tests) -> tuple[int | None, str, float, str]:
    """pytest -x on `tests` in the copy: (exit status or None on timeout, the first failing
    test or the summary, seconds, pytest's whole output)."""
    start = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": str(copy), "PYTHONDONTWRITEBYTECODE": "1"}
    command = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
               "-o", "addopts=", "-p", "no:nbval",  # no notebooks here: nbval only costs time
               *(arg for test in NEVER_IN_A_COPY for arg in ("--deselect", test)), *tests]
    try:
        result = subprocess.run(command, cwd=copy, env=env, capture_output=True, text=True,
                                timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return None, f"timed out after {TIMEOUT_S} s", time.perf_counter() - start, ""
    lines = result.stdout.strip().splitlines() or result.stderr.strip().splitlines() or ["(no output)"]
    failed = [l for l in lines if l.startswith(("FAILED", "ERROR"))]
    return (result.returncode, (failed[0] if failed else lines[-1]), time.perf_counter() - start,
            result.stdout + result.stderr)


class Outcome(NamedTuple):
    verdict: str  # "caught", "MISSED" or "ERROR"
    detail: str
    seconds: float


def try_mutant(source: Path, mutant: Mutant) -> Outcome:
    """Apply one mutant to a fresh copy of `source` and run its tests."""
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="mutant-") as folder:
        copy = copy_project(source, Path(folder))
        why_not = mutate(copy, mutant)
        if why_not:
            return Outcome("ERROR", why_not, time.perf_counter() - start)
        status, detail, _, output = run_tests(copy, mutant.tests)
    seconds = time.perf_counter() - start
    if status is None:
        return Outcome("caught", detail, seconds)
    if status == 1 and "NameError" in output:  # the replacement names what is not there
        return Outcome("ERROR", f"the mutant fails by a NameError, not by breaking a rule: "
                                f"{detail}", seconds)
    if status == 1:  # a test failed
        return Outcome("caught", detail, seconds)
    if status == 0:
        return Outcome("MISSED", detail, seconds)
    return Outcome("ERROR", f"pytest exit status {status}: {detail}", seconds)


def baseline(source: Path, mutants: list[Mutant]) -> Outcome:
    """Every mutant's tests on an unchanged copy of `source`: they must pass."""
    tests = list(dict.fromkeys(test for mutant in mutants for test in mutant.tests))
    with tempfile.TemporaryDirectory(prefix="mutant-baseline-") as folder:
        status, detail, seconds, _ = run_tests(copy_project(source, Path(folder)), tests)
    return Outcome("passed" if status == 0 else "FAILED", detail, seconds)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--list", action="store_true", help="list the mutants and where each line is")
    parser.add_argument("--only", default="", help="run the mutants whose name contains this")
    parser.add_argument("--jobs", type=int, default=2, help="mutants run at a time (default 2)")
    args = parser.parse_args(argv)

    mutants = [m for m in CATALOGUE if args.only.lower() in m.name.lower()]
    if not mutants:
        sys.exit(f"mutants: no mutant's name contains {args.only!r}.")
    if args.list:
        for mutant in mutants:
            found = occurrences(ROOT, mutant.line)
            where = ", ".join(f"{f}:{n}" for f, n, _ in found) or "NOT FOUND"
            print(f"{mutant.name}\n    {where}: {mutant.line.strip()}\n    -> {mutant.replacement}\n"
                  f"    tests: {' '.join(mutant.tests)}")
        return 2 if any(problem(m, occurrences(ROOT, m.line)) for m in mutants) else 0
    # One snapshot of the checkout for the whole run: the baseline and every mutant start from
    # the same code, whatever is edited in the checkout meanwhile.
    with tempfile.TemporaryDirectory(prefix="mutants-source-") as snapshot:
        source = copy_project(ROOT, Path(snapshot))
        problems = [p for p in (problem(m, occurrences(source, m.line)) for m in mutants) if p]
        if problems:
            print("\n".join(f"mutants: {p}" for p in problems), file=sys.stderr)
            return 2
        return run_all(source, mutants, max(1, args.jobs))


def run_all(source: Path, mutants: list[Mutant], jobs: int) -> int:
    """Every mutant and the baseline, `jobs` at a time; prints each verdict as it comes and the
    list at the end; the exit status of `main`."""
    start = time.perf_counter()
    print(f"{len(mutants)} mutants, {jobs} at a time, each against its own tests; the unchanged "
          f"tests alongside.", flush=True)
    outcomes: dict[int, Outcome] = {}
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        unchanged = pool.submit(baseline, source, mutants)
        futures = {pool.submit(try_mutant, source, m): i for i, m in enumerate(mutants)}
        for future in as_completed([unchanged, *futures]):
            if future is unchanged:
                base = future.result()
                print(f"  [the tests without a mutant: {base.verdict}, {base.seconds:.0f} s: "
                      f"{base.detail}]", flush=True)
                continue
            i = futures[future]
            outcomes[i] = outcome = future.result()
            print(f"  {outcome.verdict:6}  {mutants[i].name}  ({outcome.seconds:.0f} s)", flush=True)

    print(f"\nMutants ({time.perf_counter() - start:.0f} s in all):")
    for i, mutant in enumerate(mutants):
        outcome = outcomes[i]
        print(f"{outcome.verdict:6}  {mutant.name}\n        {outcome.detail}")
    caught = sum(o.verdict == "caught" for o in outcomes.values())
    missed = sum(o.verdict == "MISSED" for o in outcomes.values())
    errors = len(outcomes) - caught - missed
    print(f"\n{caught} of {len(mutants)} mutants caught"
          + (f", {missed} missed" if missed else "") + (f", {errors} could not run" if errors else "")
          + f"; the tests without a mutant: {base.verdict.lower()}.")
    if base.verdict != "passed":
        print(f"mutants: the mutants' tests fail without any mutant ({base.detail}), so no "
              f"'caught' above means anything: fix that first.", file=sys.stderr)
        return 2
    if errors:
        return 2
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
