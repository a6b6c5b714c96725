"""Checks of lesson 01 (MDPs, DP, Monte Carlo, tabular Q-learning): value iteration, first-visit Monte Carlo,
epsilon-greedy, the Q-learning and SARSA updates, discretisation."""

from __future__ import annotations

import functools

import gymnasium as gym
import numpy as np

from course_lib.agents import tabular
from course_lib.grading.expect import CheckFailed, expect, expect_close, expect_equal, expect_finite, expect_shape
from course_lib.grading.registry import exercise


def _random_mdp(rng, n_states: int, n_actions: int, n_terminal: int):
    """A random finite MDP (p, r, terminal) whose terminal states still have transitions and rewards of their own
    in p and r, so that an answer that forgets to hold them at 0 shows."""
    p = rng.random((n_states, n_actions, n_states)) ** 3
    p /= p.sum(axis=2, keepdims=True)
    r = rng.normal(size=(n_states, n_actions))
    terminal = np.zeros(n_states, dtype=bool)
    terminal[rng.choice(n_states, size=n_terminal, replace=False)] = True
    return p, r, terminal


@functools.lru_cache(maxsize=1)
def _cliff_model():
    return tabular.model_arrays(gym.make("CliffWalking-v1"))


def _sweeps(p, r, gamma, terminal, backup, sweeps: int) -> np.ndarray:
    v = np.zeros(len(terminal))
    for _ in range(sweeps):
        v = np.where(terminal, 0.0, backup(tabular.action_values(v, p, r, gamma, terminal)))
    return v


def reference_value_iteration(p, r, gamma, terminal, theta=1e-9):
    """The exercise's form of :func:`course_lib.agents.tabular.value_iteration`: it returns v only."""
    return tabular.value_iteration(p, r, gamma, terminal, theta).v


@exercise("01.value_iteration", points=2, reference=reference_value_iteration,
          also={"course_lib.agents.tabular.action_values": None})
def value_iteration(fn, rng):
    """v(s) <- max_a [r(s, a) + gamma sum_s' p(s' | s, a) v(s')], 0 at terminal states, until the change <= theta."""
    cases = [(*_random_mdp(rng, 6, 3, 2), 0.9) for _ in range(4)]
    cases += [(*_random_mdp(rng, int(rng.integers(3, 9)), int(rng.integers(2, 5)), 1), float(rng.uniform(0.5, 0.95)))
              for _ in range(4)]
    p_cliff, r_cliff, terminal_cliff = _cliff_model()
    cases.append((p_cliff, r_cliff, terminal_cliff, 1.0))
    for p, r, terminal, gamma in cases:
        got = expect_shape(fn(p.copy(), r.copy(), gamma, terminal.copy(), 1e-9), terminal.shape, "v")
        got = expect_finite(got, "v")
        want = tabular.value_iteration(p, r, gamma, terminal, 1e-9).v
        if np.allclose(got, want, atol=1e-5):
            continue
        expect(np.allclose(got[terminal], 0.0),
               "a terminal state must keep the value 0 (there is no future after it): do not back it up.")
        mistakes = {
            "took the mean over actions: that evaluates the uniformly random policy. Value iteration backs up the "
            "best action, max_a.": _sweeps(p, r, gamma, terminal, lambda q: q.mean(axis=1), 2000),
            "took the worst action (min): value iteration backs up the best one, max_a.":
                _sweeps(p, r, gamma, terminal, lambda q: q.min(axis=1), 2000),
            "stopped after one sweep: repeat the sweep until no value changes by more than theta.":
                _sweeps(p, r, gamma, terminal, lambda q: q.max(axis=1), 1),
        }
        if gamma < 1:
            mistakes["forgot the discount gamma in front of sum_s' p(s' | s, a) v(s')."] = \
                _sweeps(p, r, 1.0, terminal, lambda q: q.max(axis=1), 200)
        for hint, value in mistakes.items():
            if np.allclose(got, value, atol=1e-4):
                raise CheckFailed(f"v is off: it looks like you {hint}")
        expect_close(got, want, "v", atol=1e-5,
                     hint=f"(a {len(terminal)}-state MDP, gamma = {gamma:.2f}) Back up every non-terminal state with "
                          "max_a [r(s, a) + gamma sum_s' p(s' | s, a) v(s')] and repeat until converged.")


def _episodes(rng, n_states: int, count: int):
    """Random episodes that revisit states, as (states, rewards) lists."""
    out = []
    for _ in range(count):
        length = int(rng.integers(2, 12))
        out.append((list(map(int, rng.integers(n_states, size=length))), list(map(float, rng.integers(-3, 4, length)))))
    return out


@exercise("01.first_visit_mc", points=2, reference=tabular.first_visit_mc)
def first_visit_mc(fn, rng):
    """v(s) = mean over episodes of the return after the first visit to s; 0 where s is never visited."""
    fixed = ([([0, 1, 0, 2], [1.0, 2.0, 3.0, 4.0])], 0.5, 4)  # state 0 is visited twice, state 3 never
    cases = [fixed, ([([0, 1, 0, 2], [1.0, 2.0, 3.0, 4.0]), ([1, 1, 2], [-1.0, 0.0, 5.0])], 1.0, 4)]
    cases += [(_episodes(rng, 5, int(rng.integers(1, 6))), float(rng.uniform(0.5, 1.0)), 6) for _ in range(10)]
    for episodes, gamma, n_states in cases:
        given = [(list(states), list(rewards)) for states, rewards in episodes]
        got = fn(given, gamma, n_states)
        got = expect_shape(got, (n_states,), "v")
        expect(np.all(np.isfinite(got)), "v contains NaN or infinity: a state that no episode visits keeps v = 0 "
                                         "(do not divide by a zero count).")
        want = tabular.first_visit_mc(episodes, gamma, n_states)
        if np.allclose(got, want):
            continue
        if np.allclose(got, _mc_variant(episodes, gamma, n_states, every_visit=True)):
            raise CheckFailed("you averaged the returns of every visit to a state: first-visit Monte Carlo uses only "
                              "the return after the FIRST visit in each episode.")
        if np.allclose(got, _mc_variant(episodes, gamma, n_states, skip_own_reward=True)):
            raise CheckFailed("the return from S_t must start with rewards[t] (R_{t+1}, the reward right after "
                              "leaving S_t), discounted by gamma**0 = 1.")
        if np.allclose(got, _mc_variant(episodes, gamma, n_states, from_start=True)):
            raise CheckFailed("each state got the return of the whole episode: the return of a visit counts only "
                              "the rewards from that time step on.")
        if np.allclose(got, _mc_variant(episodes, 1.0, n_states)) and gamma < 1:
            raise CheckFailed("forgot the discount: R_{t+1} + gamma R_{t+2} + gamma^2 R_{t+3} + ...")
        if np.allclose(got, _mc_variant(episodes, gamma, n_states, per_episode=True)):
            raise CheckFailed("you divided by the number of episodes: average only over the episodes that visit "
                              "the state.")
        expect_close(got, want, "v", hint="For each episode, compute G_t backwards (G_t = R_{t+1} + gamma G_{t+1}); "
                                          "average G at the first visit of each state over the episodes.")


def _mc_variant(episodes, gamma: float, n_states: int, every_visit: bool = False, skip_own_reward: bool = False,
                from_start: bool = False, per_episode: bool = False) -> np.ndarray:
    """Monte Carlo estimates with one plausible mistake, to recognise it in a learner's answer."""
    totals, counts = np.zeros(n_states), np.zeros(n_states)
    for states, rewards in episodes:
        start = 1 if skip_own_reward else 0  # the off-by-one: G_t = R_{t+2} + gamma R_{t+3} + ...
        returns = [sum(gamma ** (k - t - start) * rewards[k] for k in range(t + start, len(rewards)))
                   for t in range(len(rewards))]
        seen = set()
        for t, s in enumerate(states):
            if s in seen and not every_visit:
                continue
            seen.add(s)
            totals[s] += returns[0] if from_start else returns[t]
            counts[s] += 1
    if per_episode:
        return totals / len(episodes)
    return np.divide(totals, counts, out=np.zeros(n_states), where=counts > 0)


def _as_action(value, n_actions: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise CheckFailed(f"epsilon_greedy should return an action index (an int), got {type(value).__name__}.")
    expect(0 <= int(value) < n_actions, f"action {int(value)} is outside 0..{n_actions - 1}.")
    return int(value)


@exercise("01.epsilon_greedy", points=2, reference=tabular.epsilon_greedy)
def epsilon_greedy(fn, rng):
    """With probability epsilon a uniform random action, otherwise argmax_a Q(s, a) with random tie-breaking."""
    q_values = np.array([0.1, 0.7, -0.2, 0.3])
    for _ in range(50):
        action = _as_action(fn(q_values.copy(), 0.0, rng), 4)
        expect(action == 1, "with epsilon = 0 the action must be the greedy one, argmax Q.")
    ties = np.array([1.0, 0.0, 1.0, 1.0])
    picked = {_as_action(fn(ties.copy(), 0.0, rng), 4) for _ in range(200)}
    expect(1 not in picked, "with epsilon = 0 you picked an action that is not among the best ones.")
    expect(picked == {0, 2, 3}, "when several actions share the best value, pick one of them at random "
                                "(np.argmax always returns the first one; a tie-blind agent explores badly).")
    for epsilon in (1.0, 0.3):
        n = 4000
        counts = np.bincount([_as_action(fn(q_values.copy(), epsilon, rng), 4) for _ in range(n)], minlength=4)
        want = np.full(4, epsilon / 4)
        want[1] += 1 - epsilon
        if np.any(np.abs(counts / n - want) > 0.035):
            greedy_share = counts[1] / n
            if np.isclose(greedy_share, 1 - epsilon, atol=0.03) and epsilon < 1:
                raise CheckFailed("the greedy action is chosen too rarely: a random action can also be the greedy "
                                  "one, so pick among ALL actions when exploring.")
            raise CheckFailed(f"with epsilon = {epsilon} your action frequencies are {np.round(counts / n, 2)}; "
                              "explore with probability epsilon, uniformly over all actions.")
    seed = int(rng.integers(2**32))
    runs = [[_as_action(fn(q_values.copy(), 0.5, draw), 4) for _ in range(40)]
            for draw in (np.random.default_rng(seed), np.random.default_rng(seed))]
    expect(runs[0] == runs[1], "given the same rng, your function chose different actions: draw every random number "
                               "from the rng argument (rng.random(), rng.integers(...)), not from np.random or "
                               "random, so that a seeded run repeats exactly.")


def _transition_cases(rng, n: int = 12):
    """Random small tables and transitions (about a third of them terminal), plus fixed ones."""
    fixed = [(np.array([[0.0, 1.0], [2.0, 5.0]]), 0, 1, 1.0, 1, False, 0.5, 0.9),
             (np.array([[0.0, 1.0], [2.0, 5.0]]), 0, 0, -1.0, 1, True, 0.5, 0.9)]
    for _ in range(n):
        q = rng.normal(size=(5, 3))
        s, s2 = rng.integers(5, size=2)
        yield_case = (q, int(s), int(rng.integers(3)), float(rng.normal()), int(s2), bool(rng.random() < 0.35),
                      float(rng.uniform(0.05, 1)), float(rng.uniform(0.5, 1)))
        fixed.append(yield_case)
    return fixed


# later lessons' functions that compute the same tabular TD step on one-hot features, or its target
_TD_STEPS = {"course_lib.agents.linear_sarsa.sarsa_update": None, "course_lib.agents.off_policy_td.td_update": None,
             "course_lib.agents.off_policy_td.tdc_update": None}
_TD_TARGETS = {"course_lib.agents.dqn.td_target": None, "course_lib.agents.dqn.double_td_target": None}


@exercise("01.q_learning_update", points=2, reference=tabular.q_learning_update, also={**_TD_STEPS, **_TD_TARGETS})
def q_learning_update(fn, rng):
    """In place: Q[s, a] += alpha (r + gamma max_b Q[s', b] (1 - terminated) - Q[s, a])."""
    for q, s, a, r, s2, done, alpha, gamma in _transition_cases(rng):
        got, want = q.copy(), q.copy()
        fn(got, s, a, r, s2, done, alpha, gamma)
        tabular.q_learning_update(want, s, a, r, s2, done, alpha, gamma)
        if done and np.isclose(got[s, a], q[s, a] - alpha * q[s, a]) and not np.isclose(got[s, a], want[s, a]):
            raise CheckFailed("Q[s, a] is off on a terminal step: there the target is the reward r itself; only the "
                              "bootstrap term gamma max Q(s', .) is dropped, not r.")
        expect(not np.array_equal(got, q) or np.array_equal(want, q),
               "Q was not changed: update the table in place (Q[s, a] += ...), do not build a new one.")
        changed = np.argwhere(~np.isclose(got, q))
        expect(len(changed) <= 1 and all(tuple(c) == (s, a) for c in changed),
               "only the entry Q[s, a] of the visited state and action may change.")
        mistakes = {
            "bootstrapped from a terminal state: drop gamma max Q(s', .) when terminated is True.":
                None if not done else _q_target(q, s, a, r, s2, False, alpha, gamma),
            "forgot the discount gamma on the bootstrap term.": _q_target(q, s, a, r, s2, done, alpha, 1.0),
            "used the value of the action taken, not max over the next state's actions (that is SARSA).":
                None if done else q[s, a] + alpha * (r + gamma * q[s2, a] - q[s, a]),
            "forgot the step size alpha.": _q_target(q, s, a, r, s2, done, 1.0, gamma),
        }
        if not np.isclose(got[s, a], want[s, a]):
            for hint, value in mistakes.items():
                if value is not None and np.isclose(got[s, a], value):
                    raise CheckFailed(f"Q[s, a] is off: it looks like you {hint}")
        expect_close(got, want, "Q after the update", hint="Compare your TD target with r + gamma max_b Q(s', b).")


def _q_target(q, s, a, r, s2, done, alpha, gamma) -> float:
    copy = q.copy()
    tabular.q_learning_update(copy, s, a, r, s2, done, alpha, gamma)
    return float(copy[s, a])


@exercise("01.sarsa_update", points=2, reference=tabular.sarsa_update, also={**_TD_STEPS, **_TD_TARGETS})
def sarsa_update(fn, rng):
    """In place: Q[s, a] += alpha (r + gamma Q[s', a'] (1 - terminated) - Q[s, a])."""
    ambiguous = False
    for q, s, a, r, s2, done, alpha, gamma in _transition_cases(rng):
        a2 = int(np.argmin(q[s2]))  # the next action is deliberately not the greedy one
        got, want = q.copy(), q.copy()
        fn(got, s, a, r, s2, a2, done, alpha, gamma)
        tabular.sarsa_update(want, s, a, r, s2, a2, done, alpha, gamma)
        expect(not np.array_equal(got, q) or np.array_equal(want, q),
               "Q was not changed: update the table in place (Q[s, a] += ...).")
        if not done and not np.isclose(got[s, a], want[s, a]):
            from_max = np.isclose(got[s, a], _q_target(q, s, a, r, s2, done, alpha, gamma))
            from_a = np.isclose(got[s, a], q[s, a] + alpha * (r + gamma * q[s2, a] - q[s, a]))
            if from_max and from_a:  # a is the greedy next action here: a later case tells the two apart
                ambiguous = True
                continue
            if from_a:
                raise CheckFailed("you bootstrapped from Q(s', a) with this step's action a; SARSA uses the NEXT "
                                  "action: Q(s', a') with a' = next_action.")
            if from_max:
                raise CheckFailed("you bootstrapped from max_b Q(s', b) (that is Q-learning); SARSA uses Q(s', a').")
        if done and not np.isclose(got[s, a], want[s, a]):
            raise CheckFailed("on a terminal transition the target is just r: drop the bootstrap term.")
        expect_close(got, want, "Q after the update", hint="Compare your target with r + gamma Q(s', a').")
    expect(not ambiguous, "the bootstrap term uses the wrong value of the next state: SARSA uses Q(s', a') with "
                          "a' = next_action.")


@exercise("01.discretize", points=2, reference=tabular.discretize)
def discretize(fn, rng):
    """The mixed-radix index b_0 + n_0 (b_1 + n_1 (...)) of the grid cell holding an observation."""
    edges = [np.array([-1.0, 0.0, 1.0]), np.array([0.5])]
    fixed = {(-2.0, 0.0): 0, (0.5, 0.0): 2, (0.5, 1.0): 6, (5.0, 1.0): 7, (0.0, 0.0): 2}
    for obs, want in fixed.items():
        got = fn(np.array(obs), [e.copy() for e in edges])
        if not isinstance(got, (int, np.integer)) or isinstance(got, (bool, np.bool_)):
            raise CheckFailed(f"discretize should return one int (the cell index), got {type(got).__name__}.")
        if obs == (0.0, 0.0) and got == 1:
            raise CheckFailed("a value exactly on an edge belongs to the bin above the edge (side='right').")
        if obs == (0.5, 1.0) and got == 5:
            raise CheckFailed("the second feature's bin must be multiplied by the number of bins of the first "
                              "(4 here: 3 edges make 4 bins), not by the number of edges.")
        expect_equal(int(got), want, f"the cell of observation {obs}",
                     hint="Each feature i has len(edges[i]) + 1 bins; combine the bins as a mixed-radix number "
                          "with the first feature varying fastest.")
    for _ in range(20):
        dims = int(rng.integers(1, 5))
        edges = [np.sort(rng.normal(size=rng.integers(1, 6))) for _ in range(dims)]
        obs = rng.normal(size=dims) * 1.5
        got = fn(obs.copy(), [e.copy() for e in edges])
        expect_equal(int(got), tabular.discretize(obs, edges), "the cell index of a random observation",
                     hint=f"(a {dims}-feature grid with {[len(e) + 1 for e in edges]} bins per feature)")
