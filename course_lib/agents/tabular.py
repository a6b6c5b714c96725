"""Tabular methods: dynamic programming with a model, first-visit Monte Carlo, and TD control (Q-learning, SARSA).

Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), in the book's order:

- a model of a finite MDP as arrays (:func:`model_arrays`): p(s' | s, a), the expected reward r(s, a), terminal states;
- iterative policy evaluation (section 4.1) and value iteration (section 4.4), in synchronous sweeps:

    policy evaluation:  v(s) <- sum_a pi(a | s) [ r(s, a) + gamma sum_s' p(s' | s, a) v(s') ]
    value iteration:    v(s) <- max_a        [ r(s, a) + gamma sum_s' p(s' | s, a) v(s') ]

  with v fixed at 0 in terminal states;
- first-visit Monte Carlo prediction (section 5.1): v(s) = the average of the returns that followed the first visit
  to s in each episode;
- the one-step TD control updates (sections 6.4 and 6.5):

    SARSA:       Q(s, a) <- Q(s, a) + alpha [r + gamma Q(s', a')          - Q(s, a)]
    Q-learning:  Q(s, a) <- Q(s, a) + alpha [r + gamma max_b Q(s', b)      - Q(s, a)]

  with the bootstrap term dropped when s' is terminal. A time-limit truncation is not terminal: the bootstrap stays.

Rewards follow the book's convention: the reward of the step from S_t with action A_t is R_{t+1}.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Sequence

import gymnasium as gym
import numpy as np

Method = Literal["q_learning", "sarsa"]


def model_arrays(env: gym.Env) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The model of a gymnasium toy-text environment (``CliffWalking``, ``FrozenLake``, ``Taxi``) as arrays.

    Those environments keep their dynamics in ``env.unwrapped.P[s][a]``, a list of
    ``(probability, next_state, reward, terminated)`` tuples.

    Returns:
        ``(p, r, terminal)``: ``p`` float (S, A, S) with ``p[s, a, s'] = p(s' | s, a)``; ``r`` float (S, A), the
        expected reward ``r(s, a) = sum_s' p(s' | s, a) r(s, a, s')``; ``terminal`` bool (S,), True for every state
        that some transition enters with ``terminated=True`` (its value is 0 by definition).
    """
    model = getattr(env.unwrapped, "P", None)
    if not isinstance(model, dict):
        raise ValueError(f"{env.unwrapped.__class__.__name__} has no tabular model P[s][a] (a toy-text env has one)")
    n_states, n_actions = int(env.observation_space.n), int(env.action_space.n)
    p, r = np.zeros((n_states, n_actions, n_states)), np.zeros((n_states, n_actions))
    terminal = np.zeros(n_states, dtype=bool)
    for s in range(n_states):
        for a in range(n_actions):
            for probability, s2, reward, terminated in model[s][a]:
                p[s, a, s2] += probability
                r[s, a] += probability * reward
                terminal[s2] |= bool(terminated)
    return p, r, terminal


def _check_model(p: np.ndarray, r: np.ndarray, terminal: np.ndarray, gamma: float) -> None:
    if p.ndim != 3 or p.shape[0] != p.shape[2] or r.shape != p.shape[:2] or terminal.shape != p.shape[:1]:
        raise ValueError(f"need p (S, A, S), r (S, A) and terminal (S,), got {p.shape}, {r.shape}, {terminal.shape}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")


def action_values(v: np.ndarray, p: np.ndarray, r: np.ndarray, gamma: float, terminal: np.ndarray) -> np.ndarray:
    """The one-step look-ahead q(s, a) = r(s, a) + gamma sum_s' p(s' | s, a) v(s'), with v = 0 at terminal s'.

    Args:
        v: float (S,), state values. p, r, terminal: the model (see :func:`model_arrays`). gamma: the discount.

    Returns:
        float (S, A).
    """
    return r + gamma * p @ np.where(terminal, 0.0, v)


@dataclass
class DPResult:
    """What :func:`value_iteration` and :func:`policy_evaluation` return.

    Attributes:
        v: (S,) the state values after the last sweep (0 in terminal states).
        q: (S, A) their one-step look-ahead :func:`action_values`.
        changes: (sweeps,) the largest change max_s |v_k(s) - v_{k-1}(s)| of each sweep.
    """

    v: np.ndarray
    q: np.ndarray
    changes: np.ndarray

    @property
    def sweeps(self) -> int:
        return len(self.changes)


def value_iteration(p: np.ndarray, r: np.ndarray, gamma: float, terminal: np.ndarray, theta: float = 1e-9,
                    max_sweeps: int = 100_000) -> DPResult:
    """Value iteration (Sutton & Barto, section 4.4, eq. 4.10), in synchronous sweeps from v = 0:

        v_{k+1}(s) = max_a [ r(s, a) + gamma sum_s' p(s' | s, a) v_k(s') ],   v_{k+1}(s) = 0 for terminal s,

    until a sweep changes no value by more than ``theta``. The greedy policy of the result's ``q`` is optimal.

    Args:
        p, r, terminal: the model (see :func:`model_arrays`).
        gamma: the discount in [0, 1]; with gamma = 1 every policy that value iteration prefers must reach a
            terminal state (true of a shortest-path task such as the cliff).
        theta: stop when max_s |v_{k+1}(s) - v_k(s)| <= theta (default 1e-9).
        max_sweeps: give up after this many sweeps (raises RuntimeError).
    """
    _check_model(p, r, terminal, gamma)
    v, changes = np.zeros(len(terminal)), []
    for _ in range(max_sweeps):
        new = np.where(terminal, 0.0, action_values(v, p, r, gamma, terminal).max(axis=1))
        changes.append(float(np.abs(new - v).max()))
        v = new
        if changes[-1] <= theta:
            return DPResult(v, action_values(v, p, r, gamma, terminal), np.array(changes))
    raise RuntimeError(f"value iteration did not converge in {max_sweeps} sweeps (last change {changes[-1]:.3g})")


def policy_evaluation(policy: np.ndarray, p: np.ndarray, r: np.ndarray, gamma: float, terminal: np.ndarray,
                      theta: float = 1e-9, max_sweeps: int = 100_000) -> DPResult:
    """Iterative policy evaluation (Sutton & Barto, section 4.1, eq. 4.5), in synchronous sweeps from v = 0:

        v_{k+1}(s) = sum_a pi(a | s) [ r(s, a) + gamma sum_s' p(s' | s, a) v_k(s') ],   0 for terminal s.

    Args:
        policy: float (S, A), pi(a | s); each row sums to 1 (e.g. :func:`epsilon_greedy_policy`).
        p, r, terminal: the model (see :func:`model_arrays`). gamma: the discount.
        theta: stop when no value changes by more than this (default 1e-9).
        max_sweeps: give up after this many sweeps (raises RuntimeError; with gamma = 1 a policy that may never
            reach a terminal state has no finite value).
    """
    _check_model(p, r, terminal, gamma)
    policy = np.asarray(policy, dtype=float)
    if policy.shape != r.shape or not np.allclose(policy.sum(axis=1), 1.0):
        raise ValueError(f"policy must be (S, A) = {r.shape} with rows summing to 1, got shape {policy.shape}")
    v, changes = np.zeros(len(terminal)), []
    for _ in range(max_sweeps):
        new = np.where(terminal, 0.0, (policy * action_values(v, p, r, gamma, terminal)).sum(axis=1))
        changes.append(float(np.abs(new - v).max()))
        v = new
        if changes[-1] <= theta:
            return DPResult(v, action_values(v, p, r, gamma, terminal), np.array(changes))
    raise RuntimeError(f"policy evaluation did not converge in {max_sweeps} sweeps (last change {changes[-1]:.3g})")


def epsilon_greedy_policy(q: np.ndarray, epsilon: float) -> np.ndarray:
    """The action probabilities of :func:`epsilon_greedy` for a whole table: (S, A), each row summing to 1.

    pi(a | s) = epsilon / |A| + (1 - epsilon) [a is among the k best actions of s] / k   (ties share the greedy part).
    """
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"epsilon must be in [0, 1], got {epsilon}")
    q = np.asarray(q, dtype=float)
    best = np.isclose(q, q.max(axis=1, keepdims=True), rtol=0.0, atol=1e-9)
    return epsilon / q.shape[1] + (1.0 - epsilon) * best / best.sum(axis=1, keepdims=True)


def sample_episode(env: gym.Env, policy: np.ndarray, rng: np.random.Generator, seed: int | None = None,
                   max_steps: int = 100_000) -> tuple[list[int], list[int], list[float]]:
    """One episode of a tabular policy: ``(states, actions, rewards)``, each of length T.

    ``rewards[t]`` is R_{t+1}, the reward of the step from ``states[t]`` with ``actions[t]``.

    Args:
        env: a gymnasium environment with Discrete observation and action spaces.
        policy: float (S, A), the action probabilities pi(a | s).
        rng: draws the actions. seed: passed to ``env.reset``. max_steps: safety cap (raises RuntimeError).
    """
    state, _ = env.reset(seed=seed)
    states, actions, rewards = [], [], []
    for _ in range(max_steps):
        action = int(rng.choice(policy.shape[1], p=policy[int(state)]))
        next_state, reward, terminated, truncated, _ = env.step(action)
        states.append(int(state))
        actions.append(action)
        rewards.append(float(reward))
        state = next_state
        if terminated or truncated:
            return states, actions, rewards
    raise RuntimeError(f"the episode did not end within {max_steps} steps")


def first_visit_mc(episodes: Sequence[tuple[Sequence[int], Sequence[float]]], gamma: float,
                   n_states: int) -> np.ndarray:
    """First-visit Monte Carlo prediction (Sutton & Barto, section 5.1): v(s) is the mean, over the episodes that
    visit s, of the return that follows the *first* visit to s in that episode,

        G_t = R_{t+1} + gamma R_{t+2} + ... + gamma^(T-t-1) R_T,   t the first time step with S_t = s.

    Args:
        episodes: a sequence of ``(states, rewards)`` pairs of equal length T, ``rewards[t]`` being R_{t+1}, the
            reward that followed ``states[t]`` (as :func:`sample_episode` returns them).
        gamma: the discount in [0, 1].
        n_states: the number of states S.

    Returns:
        float (S,); 0 for a state that no episode visits.
    """
    totals, counts = np.zeros(n_states), np.zeros(n_states)
    for states, rewards in episodes:
        if len(states) != len(rewards):
            raise ValueError(f"an episode needs one reward per state, got {len(states)} states, {len(rewards)} rewards")
        first = {}
        for t, s in enumerate(states):
            first.setdefault(int(s), t)
        g, returns = 0.0, np.zeros(len(rewards))
        for t in range(len(rewards) - 1, -1, -1):  # G_t = R_{t+1} + gamma G_{t+1}, backwards
            g = rewards[t] + gamma * g
            returns[t] = g
        for s, t in first.items():
            totals[s] += returns[t]
            counts[s] += 1
    return np.divide(totals, counts, out=np.zeros(n_states), where=counts > 0)


def epsilon_greedy(q_values: np.ndarray, epsilon: float, rng: np.random.Generator) -> int:
    """With probability epsilon a uniformly random action, otherwise a greedy one (ties broken at random).

    Args:
        q_values: shape (n_actions,), the action values of the current state.
        epsilon: exploration probability in [0, 1].
        rng: the random generator that makes both choices.
    """
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"epsilon must be in [0, 1], got {epsilon}")
    if rng.random() < epsilon:
        return int(rng.integers(len(q_values)))
    best = np.flatnonzero(q_values == q_values.max())
    return int(rng.choice(best))


def q_learning_update(q: np.ndarray, state: int, action: int, reward: float, next_state: int,
                      terminated: bool, alpha: float, gamma: float) -> None:
    """In place: Q[s, a] += alpha (r + gamma max_b Q[s', b] (1 - terminated) - Q[s, a])."""
    bootstrap = 0.0 if terminated else gamma * q[next_state].max()
    q[state, action] += alpha * (reward + bootstrap - q[state, action])


def sarsa_update(q: np.ndarray, state: int, action: int, reward: float, next_state: int, next_action: int,
                 terminated: bool, alpha: float, gamma: float) -> None:
    """In place: Q[s, a] += alpha (r + gamma Q[s', a'] (1 - terminated) - Q[s, a])."""
    bootstrap = 0.0 if terminated else gamma * q[next_state, next_action]
    q[state, action] += alpha * (reward + bootstrap - q[state, action])


def discretize(observation: np.ndarray, edges: list[np.ndarray]) -> int:
    """The index of the grid cell holding ``observation``: one integer in [0, prod(len(e) + 1)).

    Feature i falls in bin b_i = number of edges of ``edges[i]`` that are <= x_i (so 0 .. len(edges[i])); the cell is
    the mixed-radix number b_0 + n_0 (b_1 + n_1 (b_2 + ...)) with n_i = len(edges[i]) + 1 bins per feature.
    """
    observation = np.asarray(observation, dtype=float).ravel()
    if observation.shape[0] != len(edges):
        raise ValueError(f"observation has {observation.shape[0]} features but {len(edges)} edge arrays were given")
    index, radix = 0, 1
    for x, e in zip(observation, edges):
        index += int(np.searchsorted(e, x, side="right")) * radix
        radix *= len(e) + 1
    return index


def uniform_edges(low: np.ndarray, high: np.ndarray, bins: int) -> list[np.ndarray]:
    """Inner edges that split each interval [low_i, high_i] into ``bins`` equal bins (values outside go to the ends)."""
    if bins < 1:
        raise ValueError(f"bins must be at least 1, got {bins}")
    return [np.linspace(lo, hi, bins + 1)[1:-1] for lo, hi in zip(np.asarray(low, float), np.asarray(high, float))]


@dataclass
class TabularHistory:
    """What :func:`train` returns: per-episode returns and lengths, and the final table."""

    returns: np.ndarray
    lengths: np.ndarray
    q: np.ndarray = field(repr=False)


def train(env: gym.Env, method: Method, episodes: int, alpha: float = 0.5, gamma: float = 1.0,
          epsilon: float = 0.1, seed: int = 0, n_states: int | None = None, edges: list[np.ndarray] | None = None,
          max_steps: int = 10_000) -> TabularHistory:
    """Train a tabular agent with epsilon-greedy exploration; returns the history of the online episodes.

    Args:
        env: a gymnasium environment with a Discrete action space; Discrete observations are used as states,
            Box observations are mapped to cells by :func:`discretize` with ``edges``.
        method: "q_learning" (off-policy) or "sarsa" (on-policy).
        episodes: number of episodes. alpha, gamma, epsilon: step size, discount, exploration (default 0.5, 1, 0.1).
        seed: seeds the environment's first reset and the agent's random generator.
        n_states: table rows (default: the Discrete observation space's size, or the grid's cell count).
        edges: bin edges per feature for continuous observations (see :func:`uniform_edges`).
        max_steps: safety cap on the steps of one episode (counted as a truncation).
    """
    if method not in ("q_learning", "sarsa"):
        raise ValueError(f"method must be 'q_learning' or 'sarsa', got {method!r}")
    if edges is None and not isinstance(env.observation_space, gym.spaces.Discrete):
        raise ValueError("a continuous observation space needs `edges` (see uniform_edges)")
    encode = (lambda obs: int(obs)) if edges is None else (lambda obs: discretize(obs, edges))
    if n_states is None:
        n_states = int(env.observation_space.n) if edges is None else int(np.prod([len(e) + 1 for e in edges]))
    rng = np.random.default_rng(seed)
    q = np.zeros((n_states, env.action_space.n))
    returns, lengths = np.zeros(episodes), np.zeros(episodes, dtype=int)
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed if episode == 0 else None)
        state = encode(obs)
        action = epsilon_greedy(q[state], epsilon, rng)
        for step in range(1, max_steps + 1):
            obs, reward, terminated, truncated, _ = env.step(action)
            next_state = encode(obs)
            next_action = epsilon_greedy(q[next_state], epsilon, rng)
            if method == "sarsa":
                sarsa_update(q, state, action, reward, next_state, next_action, terminated, alpha, gamma)
            else:
                q_learning_update(q, state, action, reward, next_state, terminated, alpha, gamma)
            returns[episode] += reward
            state, action = next_state, next_action
            if terminated or truncated:
                break
        lengths[episode] = step
    return TabularHistory(returns, lengths, q)


def greedy_path(env: gym.Env, q: np.ndarray, max_steps: int = 100, seed: int = 0) -> list[int]:
    """The states visited by the greedy policy argmax_a Q(s, a) from the start state (first best action on ties)."""
    obs, _ = env.reset(seed=seed)
    path = [int(obs)]
    for _ in range(max_steps):
        obs, _, terminated, truncated, _ = env.step(int(np.argmax(q[path[-1]])))
        path.append(int(obs))
        if terminated or truncated:
            break
    return path
