"""Fitted value iteration on Mountain Car with a grid averager and an MLP (course_lib.agents.fitted_vi)."""

import numpy as np
import pytest

from course_lib.agents import fitted_vi
from course_lib.envs import mountain_car

LOW, HIGH = mountain_car.LOW, mountain_car.HIGH


def test_bellman_targets():
    next_values = np.array([[5.0, 3.0, 4.0], [10.0, 2.0, 1.0]])
    terminated = np.array([[False, False, False], [False, False, True]])
    np.testing.assert_allclose(fitted_vi.bellman_targets(next_values, terminated), [4.0, 1.0])
    np.testing.assert_allclose(fitted_vi.bellman_targets(next_values, terminated, cost=2.0), [5.0, 2.0])


def test_grid_value_function_is_an_interpolating_averager():
    grid = fitted_vi.GridValueFunction(LOW, HIGH, grid_size=11)
    plane = grid.nodes @ np.array([3.0, 50.0]) + 1.0
    grid.fit(grid.nodes, plane)
    rng = np.random.default_rng(6)
    states = rng.uniform(LOW, HIGH, size=(100, 2))
    np.testing.assert_allclose(grid.predict(states), states @ np.array([3.0, 50.0]) + 1.0, atol=1e-9)
    _, weights = grid.interpolation(states)
    assert np.all(weights >= 0) and np.allclose(weights.sum(axis=1), 1.0)
    with pytest.raises(ValueError, match="nodes"):
        grid.fit(states, states[:, 0])


def test_fitted_value_iteration_with_local_features_converges_and_drives_the_car_home():
    grid = fitted_vi.GridValueFunction(LOW, HIGH, grid_size=31)
    result = fitted_vi.fitted_value_iteration(grid, grid.nodes, iterations=400)
    assert result.values.shape == (401, 31 * 31) and result.max_change.shape == (400,)
    assert result.max_change[-1] < 1e-5
    starts = np.column_stack([np.linspace(-0.6, -0.4, 5), np.zeros(5)])
    steps = fitted_vi.greedy_steps_to_goal(grid, starts, max_steps=400)
    assert np.all(steps < 200)


def test_fitted_value_iteration_with_an_mlp_runs():
    mlp = fitted_vi.MLPValueFunction(LOW, HIGH, hidden=8, epochs=3, seed=0)
    again = fitted_vi.MLPValueFunction(LOW, HIGH, hidden=8, epochs=3, seed=0)
    states = np.random.default_rng(7).uniform(LOW, HIGH, size=(30, 2))
    np.testing.assert_array_equal(mlp.predict(states), again.predict(states))
    result = fitted_vi.fitted_value_iteration(mlp, states, iterations=2)
    assert (
        result.values.shape == (3, 30)
        and np.all(np.isfinite(result.values))
        and np.all(result.fit_error >= 0)
    )
