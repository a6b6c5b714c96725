import gymnasium as gym
import numpy as np
import pytest

from course_lib.agents import tabular
from course_lib.grading.runner import run_check


def _sweep(v, p, r, gamma, terminal):
    return np.where(terminal, 0.0, (r + gamma * p @ np.where(terminal, 0.0, v)).max(axis=1))


def vi_in_place(p, r, gamma, terminal, theta=1e-9):  # Gauss-Seidel sweeps reach the same fixed point: correct
    v = np.zeros(len(terminal))
    while True:
        change = 0.0
        for s in np.flatnonzero(~terminal):
            new = (r[s] + gamma * p[s] @ v).max()
            change, v[s] = max(change, abs(new - v[s])), new
        if change <= theta:
            return v


def vi_mean_over_actions(p, r, gamma, terminal, theta=1e-9):
    v = np.zeros(len(terminal))
    for _ in range(2000):
        v = np.where(terminal, 0.0, (r + gamma * p @ v).mean(axis=1))
    return v


def vi_terminal_backed_up(p, r, gamma, terminal, theta=1e-9):
    v = np.zeros(len(terminal))
    for _ in range(5000):
        new = (r + gamma * p @ v).max(axis=1)
        if np.abs(new - v).max() <= theta:
            return new
        v = new
    return v


def vi_one_sweep(p, r, gamma, terminal, theta=1e-9):
    return _sweep(np.zeros(len(terminal)), p, r, gamma, terminal)


def vi_no_discount(p, r, gamma, terminal, theta=1e-9):
    v = np.zeros(len(terminal))
    for _ in range(200):
        v = _sweep(v, p, r, 1.0, terminal)
    return v


def vi_min(p, r, gamma, terminal, theta=1e-9):
    v = np.zeros(len(terminal))
    for _ in range(2000):
        v = np.where(terminal, 0.0, (r + gamma * p @ v).min(axis=1))
    return v


def _returns(rewards, gamma):
    g, out = 0.0, [0.0] * len(rewards)
    for t in range(len(rewards) - 1, -1, -1):
        g = rewards[t] + gamma * g
        out[t] = g
    return out


def mc_every_visit(episodes, gamma, n_states):
    totals, counts = np.zeros(n_states), np.zeros(n_states)
    for states, rewards in episodes:
        for s, g in zip(states, _returns(rewards, gamma)):
            totals[s] += g
            counts[s] += 1
    return np.divide(totals, counts, out=np.zeros(n_states), where=counts > 0)


def mc_skips_own_reward(episodes, gamma, n_states):
    return tabular.first_visit_mc([(s, list(r[1:]) + [0.0]) for s, r in episodes], gamma, n_states)


def mc_whole_episode_return(episodes, gamma, n_states):
    totals, counts = np.zeros(n_states), np.zeros(n_states)
    for states, rewards in episodes:
        for s in set(states):
            totals[s] += _returns(rewards, gamma)[0]
            counts[s] += 1
    return np.divide(totals, counts, out=np.zeros(n_states), where=counts > 0)


def mc_no_discount(episodes, gamma, n_states):
    return tabular.first_visit_mc(episodes, 1.0, n_states)


def mc_divides_by_episodes(episodes, gamma, n_states):
    counts = np.zeros(n_states)
    for states, _ in episodes:
        counts[list(set(states))] += 1
    return tabular.first_visit_mc(episodes, gamma, n_states) * counts / len(episodes)


def mc_nan_for_unvisited(episodes, gamma, n_states):
    v = tabular.first_visit_mc(episodes, gamma, n_states)
    seen = {s for states, _ in episodes for s in states}
    return np.array([v[s] if s in seen else np.nan for s in range(n_states)])


def greedy_first_tie(q_values, epsilon, rng):
    return int(np.argmax(q_values)) if rng.random() >= epsilon else int(rng.integers(len(q_values)))


def explores_only_non_greedy(q_values, epsilon, rng):
    best = int(rng.choice(np.flatnonzero(q_values == q_values.max())))
    if rng.random() < epsilon:
        return int(rng.choice([a for a in range(len(q_values)) if a != best]))
    return best


def q_no_terminal_mask(q, s, a, r, s2, terminated, alpha, gamma):
    q[s, a] += alpha * (r + gamma * q[s2].max() - q[s, a])


def q_uses_taken_action(q, s, a, r, s2, terminated, alpha, gamma):
    q[s, a] += alpha * (r + (0 if terminated else gamma * q[s2, a]) - q[s, a])


def q_returns_copy(q, s, a, r, s2, terminated, alpha, gamma):
    q = q.copy()
    tabular.q_learning_update(q, s, a, r, s2, terminated, alpha, gamma)
    return q


def sarsa_uses_max(q, s, a, r, s2, a2, terminated, alpha, gamma):
    tabular.q_learning_update(q, s, a, r, s2, terminated, alpha, gamma)


def sarsa_uses_current_action(q, s, a, r, s2, a2, terminated, alpha, gamma):
    q[s, a] += alpha * (r + (0 if terminated else gamma * q[s2, a]) - q[s, a])


def q_zero_terminal_reward(q, s, a, r, s2, terminated, alpha, gamma):
    q[s, a] += alpha * ((0.0 if terminated else r + gamma * q[s2].max()) - q[s, a])


def greedy_with_np_random(q_values, epsilon, rng):
    if np.random.random() < epsilon:
        return int(np.random.randint(len(q_values)))
    return int(rng.choice(np.flatnonzero(q_values == q_values.max())))


def sarsa_no_terminal_mask(q, s, a, r, s2, a2, terminated, alpha, gamma):
    q[s, a] += alpha * (r + gamma * q[s2, a2] - q[s, a])


def discretize_edges_as_radix(observation, edges):
    index, radix = 0, 1
    for x, e in zip(observation, edges):
        index += int(np.searchsorted(e, x, side="right")) * radix
        radix *= len(e)
    return index


def discretize_left_side(observation, edges):
    index, radix = 0, 1
    for x, e in zip(observation, edges):
        index += int(np.searchsorted(e, x, side="left")) * radix
        radix *= len(e) + 1
    return index


MUTANTS = {
    "01.value_iteration": [vi_mean_over_actions, vi_terminal_backed_up, vi_one_sweep, vi_no_discount, vi_min],
    "01.first_visit_mc": [mc_every_visit, mc_skips_own_reward, mc_whole_episode_return, mc_no_discount,
                          mc_divides_by_episodes, mc_nan_for_unvisited],
    "01.epsilon_greedy": [greedy_first_tie, explores_only_non_greedy, greedy_with_np_random,
                          lambda q, eps, rng: int(np.argmax(q)), lambda q, eps, rng: float(np.argmax(q))],
    "01.q_learning_update": [q_no_terminal_mask, q_uses_taken_action, q_returns_copy, q_zero_terminal_reward],
    "01.sarsa_update": [sarsa_uses_max, sarsa_no_terminal_mask, sarsa_uses_current_action],
    "01.discretize": [discretize_edges_as_radix, discretize_left_side],
}


@pytest.mark.parametrize("mutant,phrase", [(q_no_terminal_mask, "terminal"), (q_uses_taken_action, "SARSA"),
                                           (q_returns_copy, "in place"), (q_zero_terminal_reward, "reward r itself")])
def test_q_learning_hints_diagnose(mutant, phrase):
    assert phrase in run_check("01.q_learning_update", mutant).message


@pytest.mark.parametrize("exercise_id,mutant,phrase", [
    ("01.sarsa_update", sarsa_uses_current_action, "this step's action a"),
    ("01.sarsa_update", sarsa_uses_max, "max_b Q(s', b)"),
    ("01.epsilon_greedy", greedy_with_np_random, "not from np.random"),
])
def test_sarsa_and_epsilon_greedy_hints_name_the_mistake(exercise_id, mutant, phrase):
    result = run_check(exercise_id, mutant)
    assert not result.passed and phrase in result.message, result.message


@pytest.mark.parametrize("exercise_id,mutant,phrase", [
    ("01.value_iteration", vi_mean_over_actions, "mean over actions"),
    ("01.value_iteration", vi_terminal_backed_up, "terminal state must keep the value 0"),
    ("01.value_iteration", vi_one_sweep, "one sweep"),
    ("01.value_iteration", vi_no_discount, "discount gamma"),
    ("01.value_iteration", vi_min, "worst action"),
    ("01.first_visit_mc", mc_every_visit, "FIRST visit"),
    ("01.first_visit_mc", mc_skips_own_reward, "start with rewards[t]"),
    ("01.first_visit_mc", mc_whole_episode_return, "whole episode"),
    ("01.first_visit_mc", mc_no_discount, "forgot the discount"),
    ("01.first_visit_mc", mc_divides_by_episodes, "number of episodes"),
    ("01.first_visit_mc", mc_nan_for_unvisited, "no episode visits"),
])
def test_dp_and_mc_hints_diagnose(exercise_id, mutant, phrase):
    result = run_check(exercise_id, mutant)
    assert not result.passed and phrase in result.message, result.message


def test_in_place_value_iteration_is_accepted():
    assert run_check("01.value_iteration", vi_in_place).passed


def test_value_iteration_finds_the_cliff_walks_shortest_path():
    env = gym.make("CliffWalking-v1")
    p, r, terminal = tabular.model_arrays(env)
    assert terminal.nonzero()[0].tolist() == [47]
    result = tabular.value_iteration(p, r, 1.0, terminal)
    assert result.v[36] == -13.0 and result.v[24] == -12.0  # 13 steps from the start, 12 from the cell above it
    assert tabular.greedy_path(env, result.q) == [36, *range(24, 36), 47]


def test_policy_evaluation_of_a_two_state_chain():
    # state 0 -> (a=0: stay, reward 0) or (a=1: to terminal state 1, reward 1); pi(1 | 0) = 1/2, gamma = 0.5
    p = np.zeros((2, 2, 2))
    p[0, 0, 0] = p[0, 1, 1] = p[1, :, 1] = 1.0
    r = np.array([[0.0, 1.0], [0.0, 0.0]])
    v = tabular.policy_evaluation(np.full((2, 2), 0.5), p, r, 0.5, np.array([False, True]), theta=1e-12).v
    assert np.isclose(v[0], 2.0 / 3.0) and v[1] == 0.0  # v = 1/2 (0 + v/2) + 1/2 * 1  =>  v = 2/3


def test_epsilon_greedy_policy_matches_epsilon_greedy_frequencies():
    q = np.array([[1.0, 1.0, 0.0, -1.0]])
    assert np.allclose(tabular.epsilon_greedy_policy(q, 0.2), [[0.45, 0.45, 0.05, 0.05]])


def test_first_visit_mc_by_hand():
    # states 0, 1, 0, 2 with rewards 1, 2, 3, 4 and gamma 0.5: G_0 = 1 + 1 + 0.75 + 0.5 = 3.25, G_1 = 2 + 1.5 + 1 = 4.5
    v = tabular.first_visit_mc([([0, 1, 0, 2], [1.0, 2.0, 3.0, 4.0])], 0.5, 4)
    assert np.allclose(v, [3.25, 4.5, 4.0, 0.0])
