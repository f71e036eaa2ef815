"""The checks of notebooks/03_double_dqn.ipynb's exercises (`check_ex_03_K`) and the helpers they
measure with; every one is also named in `explore_kit.course.exercises`. Exercises 5-7 are the
core a student writes (the Double DQN target, the replay memory, epsilon-greedy);
`explore_kit.course.ex03_training` plugs those pieces into the paper's training loop."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Callable

import numpy as np
import torch

from explore_kit.course.scoreboard import NOT_DONE, exercise_check, check_prediction, is_number, wrong
from explore_kit.learn.agent import DDQNAgent, double_dqn_target, dqn_target
from explore_kit.learn.nets import QNetwork
from explore_kit.learn.replay import Batch


def _table_net(q_rows):
    """A QNetwork without hidden layers whose output on one-hot input i is q_rows[i]."""
    q = torch.as_tensor(np.asarray(q_rows, dtype=np.float32))
    net = QNetwork(q.shape[0], q.shape[1], hidden_sizes=(), generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        net.layers[0].weight.copy_(q.T)
        net.layers[0].bias.zero_()
    return net


def library_targets(q_online, q_target, reward, gamma, done=0.0):
    """(Eq. 6, Eq. 7) from the library for rows of next-state Q-values."""
    q_online, q_target = np.atleast_2d(q_online), np.atleast_2d(q_target)
    n = len(q_online)
    eye = torch.eye(n)
    r, d = torch.full((n,), float(reward)), torch.full((n,), float(done))
    online, target = _table_net(q_online), _table_net(q_target)
    return (dqn_target(target, r, eye, d, gamma).numpy(),
            double_dqn_target(online, target, r, eye, d, gamma).numpy())


@exercise_check
def check_ex_03_3(answer, q_online=(5.0, 2.0, 4.0), q_target=(1.0, 6.0, 3.0), reward=-1.0, gamma=0.99):
    """(Y_DQN, Y_DDQN) by hand against the library."""
    if answer is None or (isinstance(answer, (tuple, list)) and None in answer):
        return False, NOT_DONE
    if not isinstance(answer, (tuple, list)) or len(answer) != 2:
        return False, f"{answer!r}: give two numbers, (Y_DQN, Y_DDQN)"
    y_dqn, y_ddqn = answer
    lib_dqn, lib_ddqn = (float(v[0]) for v in library_targets(q_online, q_target, reward, gamma))
    target = (f"Y_DQN = R + gamma * max Q_target(s') = {lib_dqn:.4f}; Y_DDQN = R + gamma * "
              f"Q_target(s', argmax Q_online(s')) = {lib_ddqn:.4f}")
    hint = ("Eq. 6 takes the target net's largest value; Eq. 7 lets the online net pick the action "
            "and the target net value it; both add R and multiply by gamma")
    for name, eq, got, lib, other in (("DQN", "Eq. 6", y_dqn, lib_dqn, lib_ddqn),
                                      ("Double DQN", "Eq. 7", y_ddqn, lib_ddqn, lib_dqn)):
        if not is_number(got):
            return False, f"the {name} target {got!r} is not a number"
        if abs(got - lib) > 1e-4:
            swapped = abs(got - other) <= 1e-4
            return wrong(f"the {name} target: {got!r} is not what {eq} gives"
                         + (" (it is the other equation's target: swapped?)" if swapped else ""),
                         hint=hint, answer=target)
    return True, f"Eq. 6 gives {lib_dqn:.4f}, Eq. 7 gives {lib_ddqn:.4f}"


def expected_max_of_normals(k: int, draws: int = 400_000, seed: int = 1) -> float:
    """E[max of k independent N(0, 1)], by simulation."""
    return float(np.random.default_rng(seed).standard_normal((draws, k)).max(axis=1).mean())


@exercise_check
def check_ex_03_1(answer, tolerance: float = 0.05):
    """The predicted bias E[max of 3 N(0, 1)] in units of sigma."""
    if answer is None:
        return False, NOT_DONE
    if not is_number(answer):
        return False, f"{answer!r} is not a number"
    truth = expected_max_of_normals(3)
    if abs(answer - truth) > tolerance:
        return wrong(f"{answer:.3f} σ is off by more than {tolerance} σ (simulate it: max of 3 draws, many times)",
                     hint=("np.random.default_rng(0).standard_normal((100_000, 3)).max(axis=1).mean(): "
                           "the mean of the largest of 3 draws, in units of sigma; it is "
                           + ("smaller" if answer > truth else "larger") + " than your number"),
                     answer=f"{truth:.3f} σ (3 / (2 sqrt(pi)) = {3 / (2 * np.sqrt(np.pi)):.3f})")
    return True, f"{answer:.3f} σ; a simulation of 400,000 draws gives {truth:.3f} σ"


@exercise_check
def check_ex_03_2(answer, measured: str):
    """The prediction "dqn", "double" or "not decided" against the experiment's verdict."""
    return check_prediction(answer, ("dqn", "double", "not decided"), measured, "the experiment says",
                            hint=("read the interval of DQN's minus Double DQN's overestimation: if it holds 0 "
                                  "nothing is decided; else its sign says which overestimates more"))


@exercise_check
def check_ex_03_4(target_gap: Callable, seed: int = 0):
    """target_gap(q_online_next, q_target_next) = Eq. 6 minus Eq. 7 per row (R = 0, gamma = 1,
    not terminal), on random Q-values and on a case where the nets agree."""
    rng = np.random.default_rng(seed)
    q_on, q_ta = rng.normal(size=(32, 3)), rng.normal(size=(32, 3))
    same = rng.normal(size=(8, 3))
    for a, b in ((q_on, q_ta), (same, same)):
        y6, y7 = library_targets(a, b, reward=0.0, gamma=1.0)
        got = np.asarray(target_gap(a, b), dtype=float)
        if got.shape != y6.shape:
            return False, f"it returned shape {got.shape}; one gap per row, {y6.shape}"
        if not np.allclose(got, y6 - y7, atol=1e-5):
            return wrong("its gaps are not Eq. 6 minus Eq. 7 of the library on random Q-values"
                         + (" (and not 0 where the two nets agree)" if a is same else ""),
                         hint=("per row: the target net's max, minus the target net's value at the action "
                               "the online net picks (argmax of q_online_next)"),
                         answer=("q_target_next.max(axis=1) - q_target_next[np.arange(len(q_online_next)), "
                                 "q_online_next.argmax(axis=1)]"))
    return True, "Eq. 6 − Eq. 7 of the library on 40 rows, 0 where the two nets are equal"


# --- the core a student writes (section 8): the TD target, the replay memory, epsilon-greedy -----


def _library_double_target(q_online, q_target, reward, done, gamma) -> np.ndarray:
    """The library's Eq. 7 (`double_dqn_target`) on rows of next-state Q-values; per-row reward
    and done; (B,) reward units."""
    q_online, q_target = np.atleast_2d(q_online), np.atleast_2d(q_target)
    eye = torch.eye(len(q_online))
    return double_dqn_target(_table_net(q_online), _table_net(q_target),
                             torch.as_tensor(reward, dtype=torch.float32), eye,
                             torch.as_tensor(done, dtype=torch.float32), gamma).numpy()


def _td_inputs(seed: int, rows: int = 48):
    """Random next-state Q-values of both nets, rewards and a mix of terminal rows (seeded)."""
    rng = np.random.default_rng(seed)
    q_online = rng.normal(size=(rows, 3)).astype(np.float32)
    q_target = rng.normal(size=(rows, 3)).astype(np.float32)
    reward = rng.choice([0.0, -1.0, -100.0, 0.5], size=rows).astype(np.float32)
    done = (rng.random(rows) < 0.3).astype(np.float32)
    done[:2] = (1.0, 0.0)   # both kinds of row, whatever the seed
    return q_online, q_target, reward, done


@exercise_check
def check_ex_03_5(td_target: Callable, gamma: float = 0.99, seeds=(0, 1)):
    """td_target(q_online_next, q_target_next, reward, done, gamma) -> Y (B,): Eq. 7 against the
    library's `double_dqn_target` on random rows (seeded), terminal rows included."""
    for seed in seeds:
        q_on, q_ta, reward, done = _td_inputs(seed)
        want = _library_double_target(q_on, q_ta, reward, done, gamma)
        got = td_target(q_on.copy(), q_ta.copy(), reward.copy(), done.copy(), gamma)
        if got is None:
            return False, NOT_DONE
        got = np.asarray(got, dtype=float)
        if got.shape != want.shape:
            return False, f"it returned shape {got.shape}; one target per row, {want.shape}"
        if np.allclose(got, want, atol=1e-4):
            continue
        rows = np.arange(len(q_on))
        other = {
            "the DQN target, Eq. 6 (the target net both picks and values the action)":
                reward + gamma * (1 - done) * q_ta.max(axis=1),
            "Q-learning's max over the online net (the online net values its own pick)":
                reward + gamma * (1 - done) * q_on.max(axis=1),
            "Eq. 7 with a terminal row (done = 1) still adding the discounted next value":
                reward + gamma * q_ta[rows, q_on.argmax(axis=1)],
            "Eq. 7 with the roles swapped (the target net picks, the online net values)":
                reward + gamma * (1 - done) * q_on[rows, q_ta.argmax(axis=1)],
        }
        for what, values in other.items():
            if np.allclose(got, values, atol=1e-4):
                return wrong(f"its targets match {what}",
                             hint=("Eq. 7: a = argmax of q_online_next per row; Y = reward + gamma * "
                                   "(1 - done) * q_target_next[row, a]"),
                             answer=("rows = np.arange(len(reward)); a = q_online_next.argmax(axis=1); "
                                     "return reward + gamma * (1 - done) * q_target_next[rows, a]"))
        return wrong("its targets are not the library's Eq. 7 on random rows",
                     hint=("Eq. 7: a = argmax of q_online_next per row; Y = reward + gamma * "
                           "(1 - done) * q_target_next[row, a]"),
                     answer=("rows = np.arange(len(reward)); a = q_online_next.argmax(axis=1); "
                             "return reward + gamma * (1 - done) * q_target_next[rows, a]"))
    return True, f"the library's Eq. 7 on {len(seeds)} x 48 random rows, terminal rows included"


class BufferArrays:
    """The storage of a replay memory, allocated once, that `MyReplayBuffer` (notebook 03) fills.

    capacity: transitions kept; obs_dim: ranges per scan (200); rng: the numpy Generator that
    must draw the batches. Arrays obs, next_obs (capacity, obs_dim) float32; action int64;
    reward float32 [reward units]; done float32 (1.0 = terminal). `next_index` (where the next
    transition goes) and `size` (how many are stored) start at 0; `batch(index)` turns rows into
    the library's `Batch` of tensors.
    """

    def __init__(self, capacity: int, obs_dim: int, rng: np.random.Generator):
        if capacity < 1:
            raise ValueError(f"Replay buffer capacity must be at least 1, got {capacity}.")
        self.capacity, self.obs_dim, self.rng = int(capacity), int(obs_dim), rng
        self.obs = np.zeros((self.capacity, self.obs_dim), dtype=np.float32)
        self.next_obs = np.zeros((self.capacity, self.obs_dim), dtype=np.float32)
        self.action = np.zeros(self.capacity, dtype=np.int64)
        self.reward = np.zeros(self.capacity, dtype=np.float32)
        self.done = np.zeros(self.capacity, dtype=np.float32)
        self.next_index = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def batch(self, index) -> Batch:
        """The rows `index` (ints) as a `Batch` of torch tensors (copies)."""
        index = np.asarray(index, dtype=np.int64)
        return Batch(torch.from_numpy(self.obs[index]), torch.from_numpy(self.action[index]),
                     torch.from_numpy(self.reward[index]), torch.from_numpy(self.next_obs[index]),
                     torch.from_numpy(self.done[index]))


def _transition(i: int, obs_dim: int):
    """Transition number i (from 1), its number written into every field so a sampled row can be
    traced back and checked whole."""
    obs = np.full(obs_dim, i, dtype=np.float32)
    return obs, i % 3, -float(i), obs + 0.5, i % 7 == 0


def _sampled_ids(buffer, batch_size: int, n_batches: int):
    """(ids of every sampled row per batch (n_batches, batch_size), a problem or None)."""
    ids = []
    for _ in range(n_batches):
        b = buffer.sample(batch_size)
        if not isinstance(b, tuple) or len(b) != 5:
            return None, "sample did not return a Batch (obs, action, reward, next_obs, done)"
        obs, action, reward, next_obs, done = (np.asarray(x) for x in b)
        if obs.shape != (batch_size, buffer.obs_dim) or action.shape != (batch_size,):
            return None, f"sample({batch_size}) returned obs of shape {obs.shape}, action {action.shape}"
        i = obs[:, 0].astype(np.int64)
        if (i < 1).any():
            return None, "sample returned an empty slot (a row never added)"
        if not (np.array_equal(action, i % 3) and np.allclose(reward, -i) and np.allclose(next_obs[:, 0], i + 0.5)
                and np.array_equal(done, (i % 7 == 0).astype(np.float32))):
            return None, "the fields of a sampled row do not belong to one transition"
        ids.append(i)
    return np.array(ids), None


@exercise_check
def check_ex_03_6(buffer_class: Callable, capacity: int = 50, batch_size: int = 16, n_batches: int = 400):
    """MyReplayBuffer(capacity, obs_dim, rng) with add and sample, against the library's
    `ReplayBuffer` fed the same transitions: the same count kept, the same transitions kept
    (the newest), batches uniform over them, drawn by its rng."""
    from explore_kit.learn.replay import ReplayBuffer

    obs_dim = 4
    hint = ("add: write the row at next_index, then move next_index on by one, wrapping round at "
            "capacity, and let size grow up to capacity; sample: uniform random row numbers below "
            "size, drawn with self.rng, turned into a Batch by self.batch")
    answer = ("add: i = self.next_index; write the five fields at row i; self.next_index = (i + 1) % "
              "self.capacity; self.size = min(self.size + 1, self.capacity). sample: return "
              "self.batch(self.rng.integers(0, self.size, size=batch_size))")
    mine, library = buffer_class(capacity, obs_dim, np.random.default_rng(0)), ReplayBuffer(capacity, obs_dim, np.random.default_rng(0))
    added = 0
    for stage_end in (30, 80, 131):   # part full, then full and overwritten twice over
        while added < stage_end:
            added += 1
            for buf in (mine, library):
                buf.add(*_transition(added, obs_dim))
        if len(mine) != len(library):
            return wrong(f"after {added} adds into a capacity of {capacity} it holds {len(mine)} transitions",
                         hint=hint, answer=answer)
        kept = set(library.obs[:len(library), 0].astype(int))
        ids, problem = _sampled_ids(mine, batch_size, n_batches)
        if problem:
            return wrong(problem, hint=hint, answer=answer)
        seen = set(ids.ravel())
        if not seen <= kept:
            return wrong(f"after {added} adds it samples transitions the memory should have dropped "
                         f"(it keeps the newest {capacity})", hint=hint, answer=answer)
        if seen != kept:
            return wrong(f"after {added} adds {len(kept - seen)} of the kept transitions are never sampled "
                         f"in {n_batches} batches", hint=hint, answer=answer)
        counts = np.array([np.sum(ids == k) for k in sorted(kept)])
        expected = ids.size / len(kept)
        if counts.min() < 0.5 * expected or counts.max() > 1.5 * expected:
            return wrong(f"its batches are not uniform: a kept transition is drawn between {counts.min()} and "
                         f"{counts.max()} times where uniform draws give about {expected:.0f}",
                         hint=hint, answer=answer)
        if any(np.array_equal(a, b) for a, b in zip(ids[:-1], ids[1:])):
            return wrong("two batches in a row are the same", hint=hint, answer=answer)
    # Drawn by its rng: the same contents and seed give the same batches, another seed others.
    copies = [buffer_class(capacity, obs_dim, np.random.default_rng(s)) for s in (5, 5, 6)]
    for buf in copies:
        for i in range(1, 41):
            buf.add(*_transition(i, obs_dim))
    draws = [_sampled_ids(buf, batch_size, 3)[0] for buf in copies]
    if not np.array_equal(draws[0], draws[1]):
        return wrong("two memories with the same contents and the same rng seed give different batches: "
                     "draw the indices with self.rng", hint=hint, answer=answer)
    if np.array_equal(draws[0], draws[2]):
        return wrong("memories with different rng seeds give the same batches: a fixed pattern, not "
                     "draws of self.rng", hint=hint, answer=answer)
    return True, (f"{added} adds into a capacity of {capacity}: the same transitions kept as the library's "
                  f"ReplayBuffer, batches uniform over them and drawn by its rng")


def _library_act(q_values, epsilon: float, rng: np.random.Generator) -> int:
    """The library's `DDQNAgent.act` itself, on given Q-values instead of a network's."""
    me = SimpleNamespace(n_actions=len(q_values), greedy=lambda obs: int(np.argmax(q_values)))
    return DDQNAgent.act(me, None, epsilon, rng)


def action_frequencies(act: Callable, q_values, epsilon: float, draws: int, seed: int) -> np.ndarray:
    """How often act(q_values, epsilon, rng) picks each action in `draws` calls (fractions)."""
    rng = np.random.default_rng(seed)
    counts = np.zeros(len(q_values))
    for _ in range(draws):
        a = act(np.array(q_values, dtype=np.float32), epsilon, rng)
        if a is None:
            raise NotImplementedError
        if isinstance(a, bool) or not isinstance(a, (int, np.integer)) or not 0 <= a < len(q_values):
            raise ValueError(f"it returned {a!r}; an action is an int in 0..{len(q_values) - 1}")
        counts[int(a)] += 1
    return counts / draws


@exercise_check
def check_ex_03_7(epsilon_greedy: Callable, draws: int = 3000):
    """epsilon_greedy(q_values, epsilon, rng) -> action: the same action frequencies as the
    library's `DDQNAgent.act` at epsilon 0, 0.25, 0.6 and 1, with the greedy action at
    each place, drawn by its rng."""
    cases = [((0.1, 0.9, -0.3), 0.0), ((2.0, -1.0, 0.5), 0.25), ((-5.0, -7.0, -2.0), 0.6),
             ((0.3, 0.2, 0.1), 1.0)]
    hint = ("one uniform draw of rng decides whether to explore (probability epsilon); exploring picks "
            "any of the 3 actions uniformly, the greedy one included; else the argmax of q_values")
    answer = ("if rng.random() < epsilon: return int(rng.integers(len(q_values))); "
              "return int(np.argmax(q_values))")
    for k, (q, epsilon) in enumerate(cases):
        mine = action_frequencies(epsilon_greedy, q, epsilon, draws, seed=k)
        library = action_frequencies(_library_act, q, epsilon, 20 * draws, seed=100 + k)
        tolerance = 5 * np.sqrt(np.maximum(library * (1 - library), 1e-4) / draws)
        if np.any(np.abs(mine - library) > tolerance):
            greedy = int(np.argmax(q))
            return wrong(f"at epsilon = {epsilon} it picks the greedy action {mine[greedy]:.0%} of the time "
                         f"(actions {', '.join(f'{f:.0%}' for f in mine)}), which the library's epsilon-greedy "
                         f"does not", hint=hint, answer=answer)
    first, again = (action_frequencies(epsilon_greedy, (0.0, 1.0, 0.5), 0.5, 200, seed=9) for _ in range(2))
    if not np.array_equal(first, again):
        return wrong("the same rng seed gives other actions: draw with the rng it is given", hint=hint, answer=answer)
    return True, f"the library's action frequencies at epsilon 0, 0.25, 0.6 and 1 ({draws} draws each)"


# --- train your agent: the student's pieces in the paper's loop, on the twin world ---------------
