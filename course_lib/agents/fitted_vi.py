"""Fitted value iteration for the Mountain Car cost-to-go, with a local averager or a neural network.

This is the lecture's "failure of nonlinear function approximation", after Boyan & Moore (1995).
Value iteration for J(s), the number of steps to the goal, repeats at sample states s_i

    J_{k+1}(s_i) = min_a [ 1 + (1 - terminated(s_i, a)) J_k(f(s_i, a)) ]

with f the known, deterministic dynamics (:func:`course_lib.envs.mountain_car.dynamics`).
In fitted value iteration J_{k+1} is an approximator, fitted to these targets and read between the samples.
A local averager (:class:`GridValueFunction`) cannot amplify an error: the iteration converges (Gordon 1995).
A small MLP (:class:`MLPValueFunction`) comes with no such guarantee.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from course_lib.envs import mountain_car


def bellman_targets(next_values: np.ndarray, terminated: np.ndarray, cost: float = 1.0) -> np.ndarray:
    """Value-iteration targets for a cost-to-go function (minimum time to the goal):

        y_i = min_a [ cost + (1 - terminated_ia) J(s'_ia) ]

    Args:
        next_values: float array (N, n_actions), the current estimate J at each successor s'_ia.
        terminated: bool array (N, n_actions), True where the move from s_i with action a reaches the goal.
        cost: cost of one step (1: the reward is -1 per step).

    Returns:
        float array (N,).
    """
    next_values = np.asarray(next_values, dtype=float)
    terminated = np.asarray(terminated, dtype=bool)
    if next_values.ndim != 2 or terminated.shape != next_values.shape:
        raise ValueError(
            f"next_values and terminated must both be (N, n_actions), got {next_values.shape} "
            f"and {terminated.shape}"
        )
    return np.min(cost + np.where(terminated, 0.0, next_values), axis=1)


class GridValueFunction:
    """A local averager: node values on a regular grid, read between nodes by multilinear interpolation.

    J(s) = sum_j phi_j(s) theta_j with "hat" features phi_j >= 0 that are non-zero only on the cells around
    node j and sum to 1.
    Fitting stores each target at its node, so every prediction is a weighted average of targets.
    The fit can never amplify an error, and fitted value iteration with it converges (Gordon 1995,
    "Stable function approximation in dynamic programming").

    Args:
        low, high: arrays (2,), the grid's corners.
        grid_size: nodes per dimension.
    """

    def __init__(self, low: np.ndarray, high: np.ndarray, grid_size: int = 41) -> None:
        if grid_size < 2:
            raise ValueError(f"grid_size must be >= 2, got {grid_size}")
        self.low, self.high, self.grid_size = np.asarray(low, float), np.asarray(high, float), grid_size
        axes = [np.linspace(lo, hi, grid_size) for lo, hi in zip(self.low, self.high)]
        self.nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
        self.theta = np.zeros(len(self.nodes))

    def interpolation(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The (at most) 4 non-zero hat features of each state: node indices and weights, both (N, 4)."""
        scaled = (
            (np.clip(states, self.low, self.high) - self.low) / (self.high - self.low) * (self.grid_size - 1)
        )
        corner = np.clip(np.floor(scaled).astype(np.int64), 0, self.grid_size - 2)
        frac = scaled - corner
        indices, weights = [], []
        for dx in (0, 1):
            for dv in (0, 1):
                indices.append((corner[:, 0] + dx) * self.grid_size + corner[:, 1] + dv)
                weights.append(
                    np.where(dx, frac[:, 0], 1 - frac[:, 0]) * np.where(dv, frac[:, 1], 1 - frac[:, 1])
                )
        return np.stack(indices, axis=1), np.stack(weights, axis=1)

    def predict(self, states: np.ndarray) -> np.ndarray:
        indices, weights = self.interpolation(states)
        return (self.theta[indices] * weights).sum(axis=1)

    def fit(self, states: np.ndarray, targets: np.ndarray) -> float:
        """Store ``targets`` at the nodes; ``states`` must be the grid's nodes. Returns the fit error (0)."""
        if states.shape != self.nodes.shape or not np.allclose(states, self.nodes):
            raise ValueError("GridValueFunction is fitted at its own nodes: pass states=value_function.nodes")
        self.theta = np.asarray(targets, dtype=float).copy()
        return 0.0


class MLPValueFunction:
    """A two-layer perceptron J(s) = w2 . tanh(W1 s~ + b1) + b2, s~ the state scaled to [-1, 1]^2.

    Each ``fit`` trains the same network further, for ``epochs`` full-batch Adam steps on the squared error.
    The lecture's network had 80 hidden units and was trained for 2000 epochs per iteration.
    Here 100 are enough to fit each target set closely, and keep the experiment short.

    Args:
        low, high: arrays (2,) used to scale the inputs.
        hidden: hidden units. Default 80 (the lecture slides, after Boyan & Moore 1995).
        epochs: optimiser steps per fit. Default 100.
        lr: Adam step size. Default 0.01.
        seed: seeds the initial weights.
    """

    def __init__(
        self,
        low: np.ndarray,
        high: np.ndarray,
        hidden: int = 80,
        epochs: int = 100,
        lr: float = 0.01,
        seed: int = 0,
    ) -> None:
        self.low, self.high, self.epochs = np.asarray(low, float), np.asarray(high, float), epochs
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            self.net = torch.nn.Sequential(
                torch.nn.Linear(2, hidden), torch.nn.Tanh(), torch.nn.Linear(hidden, 1)
            )
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=lr)

    def _inputs(self, states: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(2 * (states - self.low) / (self.high - self.low) - 1, dtype=torch.float32)

    def predict(self, states: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self.net(self._inputs(states)).squeeze(-1).double().numpy()

    def fit(self, states: np.ndarray, targets: np.ndarray) -> float:
        """Train on (states, targets); returns the final mean squared error."""
        inputs = self._inputs(states)
        labels = torch.as_tensor(targets, dtype=torch.float32)
        for _ in range(self.epochs):
            self.optimizer.zero_grad()
            loss = torch.mean((self.net(inputs).squeeze(-1) - labels) ** 2)
            loss.backward()
            self.optimizer.step()
        return loss.item()


@dataclass
class FVIResult:
    """What :func:`fitted_value_iteration` returns.

    Attributes:
        values: (iterations + 1, N) the fitted J at the sample states after each iteration (row 0: initial).
        max_change: (iterations,) max_i |J_k(s_i) - J_{k-1}(s_i)|, which goes to 0 if the iteration converges.
        fit_error: (iterations,) the approximator's training error on each iteration's targets.
    """

    values: np.ndarray
    max_change: np.ndarray
    fit_error: np.ndarray


def fitted_value_iteration(
    value_function, states: np.ndarray, iterations: int, cost: float = 1.0
) -> FVIResult:
    """Fitted (approximate) value iteration for the Mountain Car cost-to-go:

        J_{k+1} = fit( s_i -> min_a [cost + (1 - terminated) J_k(f(s_i, a))] )

    with f the deterministic dynamics (:func:`course_lib.envs.mountain_car.dynamics`).
    The targets are those of :func:`bellman_targets`.

    Args:
        value_function: an object with ``predict(states) -> (N,)`` and ``fit(states, targets) -> float``
            (:class:`GridValueFunction` or :class:`MLPValueFunction`); it is trained in place.
        states: (N, 2) the sample states at which the targets are computed and fitted.
        iterations: number of value-iteration sweeps.
        cost: cost per step.

    Returns:
        An :class:`FVIResult`.
    """
    states = np.asarray(states, dtype=float)
    n_actions = 3
    successors, terminated = mountain_car.dynamics(
        np.repeat(states, n_actions, axis=0), np.tile(np.arange(n_actions), len(states))
    )
    terminated = terminated.reshape(len(states), n_actions)
    values = [value_function.predict(states)]
    fit_error = np.zeros(iterations)
    for k in range(iterations):
        next_values = value_function.predict(successors).reshape(len(states), n_actions)
        fit_error[k] = value_function.fit(states, bellman_targets(next_values, terminated, cost))
        values.append(value_function.predict(states))
    values = np.array(values)
    return FVIResult(values, np.abs(np.diff(values, axis=0)).max(axis=1), fit_error)


def greedy_steps_to_goal(value_function, start_states: np.ndarray, max_steps: int = 1000) -> np.ndarray:
    """Steps the one-step-lookahead greedy policy a_t = argmin_a [1 + J(f(s_t, a))] needs to reach the goal.

    Args:
        value_function: anything with ``predict(states) -> (N,)``.
        start_states: (K, 2) start states.
        max_steps: give up after this many steps (the result is then ``max_steps``).

    Returns:
        int array (K,).
    """
    states = np.array(start_states, dtype=float)
    steps = np.full(len(states), max_steps, dtype=np.int64)
    active = np.ones(len(states), dtype=bool)
    for t in range(max_steps):
        candidates, done = mountain_car.dynamics(
            np.repeat(states, 3, axis=0), np.tile(np.arange(3), len(states))
        )
        lookahead = np.where(done, 0.0, value_function.predict(candidates)).reshape(-1, 3)
        choice = np.argmin(lookahead, axis=1)
        rows = np.arange(len(states)) * 3 + choice
        states, done = candidates[rows], done[rows]
        newly_done = active & done
        steps[newly_done] = t + 1
        active &= ~done
        if not active.any():
            break
    return steps
