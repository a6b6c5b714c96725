"""Mountain Car's physics in numpy: the state box and one step for a batch of states.

The task is Example 10.1 of Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018).
The agents run on gymnasium's own ``MountainCar-v0``.
This module restates that environment's ``step`` equations, for methods that need the model f(s, a) itself
(fitted value iteration), and the box of positions x velocities that a tile coder or a grid spans:

    x in [-1.2, 0.6], v in [-0.07, 0.07]; a = 0 (push left), 1 (no push), 2 (push right)
    v' = clip(v + 0.001 (a - 1) - 0.0025 cos(3 x), -0.07, 0.07),     x' = clip(x + v', -1.2, 0.6)
"""

from __future__ import annotations

import numpy as np

# The corners (position, velocity) of the box that MountainCar-v0's observations lie in.
LOW = np.array([-1.2, -0.07])
HIGH = np.array([0.6, 0.07])


def dynamics(states: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One step of gymnasium's ``MountainCar-v0`` physics for a batch of states (the equations of ``step``).

        v' = clip(v + 0.001 (a - 1) - 0.0025 cos(3 x), -0.07, 0.07)     x' = clip(x + v', -1.2, 0.6)
        v' = 0 if x' = -1.2 and v' < 0                                   terminated = x' >= 0.5 and v' >= 0

    Args:
        states: float array (N, 2) of (position, velocity).
        actions: int array (N,) with values 0 (push left), 1 (no push), 2 (push right).

    Returns:
        (next_states (N, 2), terminated (N,) bool).
    """
    states = np.asarray(states, dtype=float)
    actions = np.asarray(actions)
    if states.ndim != 2 or states.shape[1] != 2 or actions.shape != states.shape[:1]:
        raise ValueError(f"need states (N, 2) and actions (N,), got {states.shape} and {actions.shape}")
    if np.any((actions < 0) | (actions > 2)):
        raise ValueError("Mountain Car actions are 0, 1 or 2")
    position, velocity = states[:, 0], states[:, 1]
    velocity = np.clip(velocity + (actions - 1) * 0.001 - 0.0025 * np.cos(3 * position), -0.07, 0.07)
    position = np.clip(position + velocity, -1.2, 0.6)
    velocity = np.where((position == -1.2) & (velocity < 0), 0.0, velocity)
    terminated = (position >= 0.5) & (velocity >= 0.0)
    return np.stack([position, velocity], axis=1), terminated
