"""Baird's counterexample: the seven-state Markov process on which off-policy semi-gradient TD diverges.

The process and its linear features are those of Sutton & Barto, *Reinforcement Learning: An Introduction*
(2nd ed., 2018), section 11.2 and Figure 11.1, which the lecture slides "Introduction to Deep Reinforcement
Learning" (ATR Computational Neuroscience Labs, course "Brain-Inspired Artificial Intelligence") reproduce.

Two objects live here:

* :class:`BairdCounterexample` is the *problem*: the transition probabilities, the 7 x 8 feature matrix, the
  discount, the behaviour and target policies. The algorithms of ``course_lib.agents.off_policy_td`` take it
  as input.
* :class:`BairdEnv` is the same process as a ``gymnasium.Env`` (registered as ``course/Baird-v0``) for
  learners who want to step through it by hand. It samples its transitions with the problem's own
  :meth:`BairdCounterexample.sample_next_state`, so the two can never disagree.

States are numbered 0..6: states 0..5 are the six "upper" states (the book's states 1..6) and state 6 is the
"lower", seventh state. Action 0 is the *dashed* action, action 1 the *solid* one.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

DASHED = 0
SOLID = 1
N_STATES = 7
N_FEATURES = 8
LOWER_STATE = 6


class BairdCounterexample:
    """Baird's counterexample as a linear policy-evaluation problem (Sutton & Barto, section 11.2).

    Dynamics: the dashed action moves to one of the six upper states (0..5) with probability 1/6 each, the
    solid action moves to the lower state 6.
    Every reward is 0, so the true value of every state is 0 under any policy.

    Linear features (one row per state, one column per weight)::

        upper state i (i = 0..5):  v(i) = 2 w_i + w_7        (the book's 2 w_{i+1} + w_8)
        lower state 6:             v(6) = w_6 + 2 w_7        (the book's w_7 + 2 w_8)

    The feature matrix has rank 7, so these eight weights can represent every value function on the seven
    states, ``v = 0`` included: the divergence is not a lack of representational power.

    | Attribute | Shape | Meaning |
    |---|---|---|
    | ``features`` | (7, 8) | row s is the feature vector x(s) |
    | ``transitions`` | (7, 2, 7) | ``transitions[s, a, s2]`` = p(s2 given s, a) |
    | ``rewards`` | (7, 2) | expected reward r(s, a), all zero |
    | ``behaviour_policy`` | (7, 2) | b(a given s): dashed 6/7, solid 1/7 in every state |
    | ``target_policy`` | (7, 2) | pi(a given s): always solid |
    | ``gamma`` | float | discount, 0.99 in the book |

    Args:
        gamma: discount factor in [0, 1). Default 0.99 (Sutton & Barto, Figure 11.2).
    """

    n_states = N_STATES
    n_actions = 2
    n_features = N_FEATURES

    def __init__(self, gamma: float = 0.99) -> None:
        if not 0.0 <= gamma < 1.0:
            raise ValueError(f"gamma must lie in [0, 1) for this continuing task, got {gamma}")
        self.gamma = float(gamma)

        features = np.zeros((N_STATES, N_FEATURES))
        for upper in range(LOWER_STATE):
            features[upper, upper] = 2.0
            features[upper, N_FEATURES - 1] = 1.0
        features[LOWER_STATE, LOWER_STATE] = 1.0
        features[LOWER_STATE, N_FEATURES - 1] = 2.0
        self.features = features

        transitions = np.zeros((N_STATES, 2, N_STATES))
        transitions[:, DASHED, :LOWER_STATE] = 1.0 / LOWER_STATE
        transitions[:, SOLID, LOWER_STATE] = 1.0
        self.transitions = transitions
        self.rewards = np.zeros((N_STATES, 2))

        self.behaviour_policy = np.tile([6.0 / 7.0, 1.0 / 7.0], (N_STATES, 1))
        self.target_policy = np.tile([0.0, 1.0], (N_STATES, 1))
        for array in (
            self.features,
            self.transitions,
            self.rewards,
            self.behaviour_policy,
            self.target_policy,
        ):
            array.setflags(write=False)

    def policy_transition_matrix(self, policy: np.ndarray) -> np.ndarray:
        """State-to-state transitions P_pi[s, s2] = sum_a pi(a given s) p(s2 given s, a), shape (7, 7)."""
        policy = self._check_policy(policy)
        return np.einsum("sa,sat->st", policy, self.transitions)

    def policy_rewards(self, policy: np.ndarray) -> np.ndarray:
        """Expected one-step reward r_pi[s] = sum_a pi(a given s) r(s, a), shape (7,)."""
        policy = self._check_policy(policy)
        return np.einsum("sa,sa->s", policy, self.rewards)

    def state_distribution(self) -> np.ndarray:
        """The behaviour policy's stationary state distribution mu, shape (7,): uniform, 1/7 per state.

        Under b every state moves to each upper state with probability (6/7)(1/6) = 1/7 and to the lower state
        with probability 1/7, so mu is uniform. It is computed here (left eigenvector of P_b) rather than
        assumed.
        """
        p_b = self.policy_transition_matrix(self.behaviour_policy)
        eigenvalues, eigenvectors = np.linalg.eig(p_b.T)
        mu = np.real(eigenvectors[:, np.argmin(np.abs(eigenvalues - 1.0))])
        return mu / mu.sum()

    def true_values(self) -> np.ndarray:
        """v_pi = (I - gamma P_pi)^{-1} r_pi for the target policy, shape (7,) (all zero here)."""
        p_pi = self.policy_transition_matrix(self.target_policy)
        return np.linalg.solve(np.eye(N_STATES) - self.gamma * p_pi, self.policy_rewards(self.target_policy))

    def values(self, w: np.ndarray) -> np.ndarray:
        """Approximate values v(s, w) = x(s) . w for every state; ``w`` of shape (8,) or (T, 8)."""
        w = np.asarray(w, dtype=float)
        if w.shape[-1] != N_FEATURES:
            raise ValueError(f"w must have {N_FEATURES} components in its last axis, got shape {w.shape}")
        return w @ self.features.T

    def sample_action(self, policy: np.ndarray, state: int, rng: np.random.Generator) -> int:
        """Draw an action from ``policy[state]`` with ``rng``."""
        self._check_state(state)
        return int(rng.choice(2, p=self._check_policy(policy)[state]))

    def sample_next_state(self, state: int, action: int, rng: np.random.Generator) -> int:
        """Draw S' from p(. given state, action) with ``rng``: uniform over 0..5 when dashed, 6 when solid."""
        self._check_state(state)
        if action not in (DASHED, SOLID):
            raise ValueError(f"action must be 0 (dashed) or 1 (solid), got {action!r}")
        return int(rng.choice(N_STATES, p=self.transitions[state, action]))

    def _check_state(self, state: int) -> None:
        if not (isinstance(state, (int, np.integer)) and 0 <= state < N_STATES):
            raise ValueError(f"state must be an integer in 0..{N_STATES - 1}, got {state!r}")

    def _check_policy(self, policy: np.ndarray) -> np.ndarray:
        policy = np.asarray(policy, dtype=float)
        if policy.shape != (N_STATES, 2) or not np.allclose(policy.sum(axis=1), 1.0) or np.any(policy < 0):
            raise ValueError(
                f"a policy must be a (7, 2) array of action probabilities per state, got {policy!r}"
            )
        return policy


class BairdEnv(gym.Env):
    """Baird's seven-state counterexample as a gymnasium environment.

    ## Description

    Baird's counterexample is the seven-state Markov process of Sutton & Barto (2nd ed., 2018), section 11.2
    and Figure 11.1, which the lecture slides "Introduction to Deep Reinforcement Learning" reproduce.
    Every reward is 0, so every state's true value is 0, yet off-policy semi-gradient TD with the problem's
    linear features diverges on it: the deadly triad in its smallest form.
    This environment lets a learner step through the process by hand; the course's algorithms read the problem
    itself, ``env.problem`` (a :class:`BairdCounterexample`).
    Transitions are drawn with the problem's own :meth:`BairdCounterexample.sample_next_state`, so the two can
    never disagree.

    ## Action Space

    ``Discrete(2)``:

    | Num | Action | Effect |
    |---|---|---|
    | 0 | dashed | move to one of the upper states 0..5, each with probability 1/6 |
    | 1 | solid | move to the lower state 6 |

    The effect is the same from every state.
    An action outside {0, 1} raises ``ValueError``.

    ## Observation Space

    ``Discrete(7)``, the state:

    | Num | Observation |
    |---|---|
    | 0..5 | the six upper states (the book's states 1..6) |
    | 6 | the lower state (the book's seventh state) |

    ## Rewards

    Always 0.

    ## Starting State

    Uniform over the seven states (the behaviour policy's stationary distribution).

    ## Episode End

    The task is continuing: it never terminates.
    The registered ``course/Baird-v0`` truncates after 1000 steps, the length of the runs in Sutton & Barto's
    Figure 11.2.

    ## Arguments

    | Argument | Default | Meaning |
    |---|---|---|
    | ``render_mode`` | None | None or ``"rgb_array"``: the seven states drawn, the current one filled |
    | ``problem`` | ``BairdCounterexample()`` | the process to simulate, ``env.problem`` |

    The behaviour policy (dashed 6/7, solid 1/7) and the target policy (always solid) are
    ``env.problem.behaviour_policy`` and ``env.problem.target_policy``; the features ``env.problem.features``.
    The default problem's discount, 0.99, is that of Sutton & Barto's Figure 11.2 (see
    :class:`BairdCounterexample`).

    ## Version History

    - v0: first version: Baird's counterexample with the book's dashed and solid actions, zero rewards and a
      uniform start, truncated after 1000 steps when made with ``gymnasium.make``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, render_mode: str | None = None, problem: BairdCounterexample | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.problem = problem if problem is not None else BairdCounterexample()
        self.observation_space = spaces.Discrete(N_STATES)
        self.action_space = spaces.Discrete(2)
        self._state: int | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._state = int(self.np_random.integers(N_STATES))
        return self._state, {}

    def step(self, action):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be 0 (dashed) or 1 (solid), got {action!r}")
        self._state = self.problem.sample_next_state(self._state, int(action), self.np_random)
        return self._state, 0.0, False, False, {}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        height, width = 160, 420
        image = np.full((height, width, 3), 255, dtype=np.uint8)
        rows, cols = np.mgrid[0:height, 0:width]
        centres = [(45, 45 + 66 * i) for i in range(LOWER_STATE)] + [(125, width // 2)]
        for state, (row, col) in enumerate(centres):
            distance = np.hypot(rows - row, cols - col)
            image[distance <= 24] = (40, 90, 200) if state == self._state else (225, 225, 235)
            image[(distance > 22) & (distance <= 24)] = (30, 30, 30)
        return image
